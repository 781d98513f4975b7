"""reproduce_table1 --contacts: one table per m, JSON keyed m -> family -> method, outcomes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from reflex_envs.benchmarking.contact_outcomes import OUTCOMES
from reflex_envs.jobs import reproduce_table1, table1_contacts


def test_contacts_tables_and_json_keyed_by_m(tmp_path: Path, capsys) -> None:
    table, outcomes, flat = tmp_path / "t.json", tmp_path / "o.json", tmp_path / "x.json"
    common = ["--trials", "2", "--shapes", "ellipsoid,torus", "--methods", "cfgd,cfgd_spread"]
    reproduce_table1.main([*common, "--contacts", "2,3", "--json", str(table),
                           "--outcomes", str(outcomes)])  # fmt: skip
    out = capsys.readouterr().out
    assert "Convergence rates (%) of PGD and CFGD over 2" in out
    assert "Non-degenerate convergence (%) with m = 3 contacts over 2" in out
    rates = json.loads(table.read_text())
    assert set(rates) == {"2", "3"}
    assert set(rates["2"]) == {"ellipsoid", "torus"}
    assert set(rates["2"]["ellipsoid"]) == {"cfgd"}  # the variants are CFGD for two contacts
    assert set(rates["3"]["torus"]) == {"cfgd", "cfgd_spread"}
    counts = json.loads(outcomes.read_text())
    assert set(counts) == {"3"}
    for per_method in counts["3"].values():
        for c in per_method.values():
            gaps = c.pop("median_gap")
            assert set(c) == set(OUTCOMES) and sum(c.values()) == 2
            assert set(gaps) <= set(OUTCOMES) and all(g >= 0 for g in gaps.values())
    for shape, per_method in rates["3"].items():
        for method, rate in per_method.items():
            assert rate == counts["3"][shape][method]["converged"] / 2
    # The m = 2 table of the keyed file is the plain table of the same seeds.
    reproduce_table1.main([*common, "--json", str(flat)])
    assert json.loads(flat.read_text()) == rates["2"]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--contacts", "1"], "--contacts takes integers in 2-16"),
        (["--contacts", "3,x"], "--contacts takes integers in 2-16"),
        (["--contacts", "3,3"], "lists a number twice"),
        (["--methods", "newton"], "--methods takes a subset of pgd, cfgd, cfgd_spread"),
        (["--contacts", "2", "--methods", "cfgd_spread"], "needs pgd or cfgd"),
        (["--outcomes", "o.json"], "--outcomes needs --contacts with some m >= 3"),
    ],
)
def test_bad_contact_arguments_are_rejected(args: list[str], message: str, capsys) -> None:
    with pytest.raises(SystemExit):
        reproduce_table1.parse_args(args)
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("method", [*reproduce_table1.METHODS, *table1_contacts.VARIANTS])
def test_each_method_resolves_through_the_policy_specs(method: str) -> None:
    policy = table1_contacts.contact_policy(method)
    assert type(policy).__name__ == "AntipodalPolicy" and policy.method == method


def test_chunks_on_two_workers_are_those_of_one_in_job_order() -> None:
    jobs = [("ellipsoid", "cfgd", 3, [0, 1]), ("torus", "cfgd_barrier", 3, [2])]
    serial = table1_contacts.run_chunks(jobs, 1, desc="one")
    assert table1_contacts.run_chunks(jobs, 2, desc="two") == serial
    assert [len(chunk) for chunk in serial] == [2, 1]
