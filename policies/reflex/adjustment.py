"""Which grasp-adjustment field the reflex policy tracks, per method and number of contacts.

The one place that picks the field: :func:`adjustment_field`. For two contacts it is the
paper's eq. (8) (CFGD) or eq. (4) (PGD). For m contacts both fields take their direct m-contact
form (:mod:`policies.reflex.fields`): the stability angles phi_i = angle(n_i, cbar - c_i) to the
contacts' centroid cbar, f = sum_i phi_i, PGD descending f, CFGD moving each contact down the
other contacts' angles, sum_{j != i} grad_{c_i} phi_j. ``m_contact="barrier"`` gives CFGD the
separation-barrier variant adopted on the analytic surfaces
(:func:`~policies.reflex.fields.m_contact_adjustment_velocity`) instead.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from policies.reflex.fields import (
    Rows,
    cfgd_velocity,
    m_contact_adjustment_velocity,
    pgd_velocity,
)
from reflex_envs.checks import check_choice

Field = Callable[[np.ndarray, np.ndarray, float], np.ndarray]
"""``(points (m, 3) [m], normals (m, 3), V_a [m^2/s]) -> tangential velocities (m, 3) [m/s]``."""

RowField = Callable[[Rows, Rows, float], list[list[float]]]
"""A :data:`Field` on m rows of 3 Python floats, returning m lists: a field's ``rows``
attribute, where it has one (:func:`field_rows`)."""


METHODS = ("cfgd", "pgd", "vanilla")
"""Reflex methods: eq. (8), eq. (4), or none (closing, then the lift at once)."""

FIELDS: dict[str, Field | None] = {
    "cfgd": cfgd_velocity,
    "pgd": pgd_velocity,
    "vanilla": None,
}
"""Eq. (8) and eq. (4): the paper's fields for two fingertips, and their direct generalisation
for m >= 3."""

M_CONTACT_VARIANTS: dict[str, dict[str, Field | None]] = {
    "direct": FIELDS,
    "barrier": {**FIELDS, "cfgd": m_contact_adjustment_velocity},
}
"""The m >= 3 field sets by name: the direct generalisation (the default), or CFGD with the
separation barrier of the analytic m-contact study (PGD stays direct)."""


def adjustment_field(method: str, n_contacts: int, m_contact: str = "direct") -> Field | None:
    """The adjustment field of ``method`` for ``n_contacts`` fingertips (None for vanilla);
    ``m_contact`` names the :data:`M_CONTACT_VARIANTS` set used for three or more."""
    check_choice("method", method, METHODS)
    check_choice("m_contact", m_contact, tuple(M_CONTACT_VARIANTS))
    if n_contacts < 2:
        raise ValueError(f"grasp adjustment needs at least 2 contacts, got {n_contacts}")
    fields = FIELDS if n_contacts == 2 else M_CONTACT_VARIANTS[m_contact]
    return fields[method]


def field_rows(field: Field, points: Rows, normals: Rows, speed: float) -> list[list[float]]:
    """``field``'s velocities [m/s] at m contact rows (points [m], normals; Python floats), as m
    lists: the field's own row form ``field.rows`` where it has one (the same arithmetic, e.g.
    :func:`~policies.reflex.fields.cfgd_rows`), else the field on new arrays of the rows."""
    rows: RowField | None = getattr(field, "rows", None)
    if rows is not None:
        return rows(points, normals, speed)
    return field(np.array(points), np.array(normals), speed).tolist()
