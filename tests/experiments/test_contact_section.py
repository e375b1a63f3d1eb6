"""reproduce's section "On contact physics" without the MuJoCo extra: one line, no run."""

from __future__ import annotations

import pytest

from bimanual.experiments import comparison as cmp
from bimanual.experiments import contact_section
from bimanual.scenario import Scenario


def test_without_the_mujoco_extra_the_section_is_one_line_and_runs_nothing(
    paper: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    message = "the MuJoCo backend needs the optional extra: pip install -e '.[mujoco]'"
    monkeypatch.setattr(contact_section, "mujoco_missing", lambda: message)

    def no_runs(*_a: object, **_k: object) -> None:
        raise AssertionError("a run started without MuJoCo")

    monkeypatch.setattr(cmp, "run_paired", no_runs)
    controls = cmp.FuzzyControls(cmp.fuzzy_range(paper), None, None, (), 0)
    got = contact_section.contact_comparison(paper, controls, 2, quick=True)
    assert isinstance(got, contact_section.ContactSkipped)
    section = got.section()
    assert section.title == contact_section.TITLE and not section.tables
    assert len(section.text) == 1 and "\n" not in section.text[0] and message in section.text[0]
    assert got.summary() == {"run": False, "reason": section.text[0]}


def test_the_sections_runs_are_counted_for_the_progress_bar() -> None:
    assert contact_section.planned_runs(10, quick=False) == 4 * 11
    assert contact_section.planned_runs(10, quick=True) == 2
