"""Whether a task's or limit's in-place writers still describe what its ``compute_*`` gives."""

from __future__ import annotations

from collections.abc import Sequence


def defining_class(cls: type, name: str) -> type:
    """The class in ``cls``'s MRO whose own namespace defines attribute ``name``."""
    return next(klass for klass in cls.__mro__ if name in vars(klass))


def writes_in_place(cls: type, compute: str, writers: Sequence[str], generic: type) -> bool:
    """Whether ``cls`` may be written in place by its ``writers`` instead of evaluating its
    ``compute`` method: each writer is ``generic``'s own (which evaluates ``compute``) or defined
    by the class that defines ``compute`` or by a subclass of it. A subclass that overrides
    ``compute`` alone thus gets False, so its override takes effect."""
    owner = defining_class(cls, compute)
    return all(
        writer is generic or issubclass(writer, owner)
        for writer in (defining_class(cls, name) for name in writers)
    )
