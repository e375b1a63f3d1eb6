"""Suite-wide set-up and tiers.

Order: the compile-mode audit first. ``tests/test_jit_policy.py``'s audit compiles every kernel
the runs reach in a fresh process (``tests/jit_audit.py``). With the suite's numba cache still
empty (a fresh clone, CI) it compiles into that cache, so it runs before any other test: it is
then the suite's first compilation, which every later test loads, while the other xdist worker
runs tests. (A warm-up on both cores before any test was tried and dropped: each half
compiled the kernels both need, 257 s of CPU in 137 s, while no test ran.)

Tiers (markers registered in pyproject.toml): ``browser`` (Debian's chromium through
Playwright), ``mujoco`` (the MuJoCo backend), ``learn`` (Stable-Baselines3 and torch) by file,
and ``slow`` by name: the tests that took 2 s or more (``pytest -n 2 --durations=0`` on this
2-core machine). The fast tier a developer runs after every change::

    pytest -n 2 -m "not slow and not browser and not mujoco and not learn"

CI runs everything.

Fixtures for every folder: ``paper``, the paper's scenario as shipped, and ``cli``, the command
line run in the test's own process (:func:`bimanual.cli.main`, which ``python -m bimanual.cli``
calls with the process's arguments), for the bad-input checks: a process of its own costs
2-3 s of imports a case. ``tests/sim/test_simulate_cli.py`` keeps one check in a real process.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from bimanual.cli import main
from bimanual.scenario import Scenario, load_scenario

PAPER = Path(__file__).resolve().parent.parent / "configs" / "paper.toml"


AUDIT = (
    "test_jit_policy.py::test_nothing_compiles_in_an_inherited_mode_and_no_kernel_returns_an_array"
)

#: Marker of every test in a file (paths relative to the repository).
FILE_MARKERS = {
    "tests/teleop/test_browser_e2e.py": "browser",
    "tests/teleop/test_page_e2e.py": "browser",
    "tests/teleop/test_page_pacing.py": "browser",
    "tests/teleop/test_page_session.py": "browser",
    "tests/mujoco/": "mujoco",
    "tests/envs/test_learn.py": "learn",
}

#: Files whose tests compile no kernel (parsers, schemas, the docs site, the sources): run
#: by the other xdist worker while the audit, the first test, compiles into an empty cache.
#: (With them there, the suite on an empty cache took 463 s, against 504 s before.)
BESIDE_AUDIT = (
    "tests/test_fuzz_parsers.py",
    "tests/test_docs_site.py",
    "tests/test_import_rules.py",
    "tests/test_sources.py",
    "tests/test_citation.py",
    "tests/test_pins.py",
    "tests/fuzzy/test_fuzzy_fis.py",
    "tests/operator/test_spec.py",
    "tests/scenario/test_key_units.py",
    "tests/scenario/test_scenario_schema.py",
    "tests/scenario/test_scenario_extends.py",
)

#: Tests (``file::function``, every parametrisation) of 2 s or more: the ``slow`` tier.
SLOW = frozenset(
    {
        "tests/test_jit_policy.py::"
        "test_nothing_compiles_in_an_inherited_mode_and_no_kernel_returns_an_array",
        "tests/experiments/test_tune.py::test_a_seeded_study_with_trials_in_flight_repeats_exactly",
        "tests/experiments/test_tune.py::test_a_killed_tuning_resumes_where_it_stopped",
        "tests/experiments/test_tune.py::test_a_tuned_scenario_keeps_the_base_its_input_extends",
        "tests/experiments/test_reproduce.py::"
        "test_a_sigkilled_reproduce_leaves_no_worker_and_no_false_complete_run",
        "tests/experiments/test_reproduce.py::"
        "test_the_compile_stage_compiles_what_the_runs_call_after_it",
        "tests/experiments/test_sweep.py::test_one_and_two_workers_give_the_same_dataset",
        "tests/experiments/test_compare_kill.py::"
        "test_a_sigkill_never_leaves_a_false_complete_comparison",
        "tests/experiments/test_cluster.py::"
        "test_a_sweep_on_a_started_cluster_equals_the_local_one_and_survives_a_killed_worker",
        "tests/experiments/test_duel.py::test_a_short_duel_reports_paired_held_out_statistics",
        "tests/metrics/test_descriptors.py::test_an_added_metric_reaches_every_consumer",
        "tests/sim/test_simulate_cli.py::test_bad_input_is_one_line_and_exit_2",
        "tests/operator/test_reactive.py::"
        "test_in_a_run_with_no_force_feedback_the_leader_follows_the_plan",
        "tests/sim/test_simulate_interrupts.py::"
        "test_a_sigkill_at_any_moment_leaves_no_false_complete_run",
        "tests/sim/test_simulate_interrupts.py::test_a_real_signal_saves_the_run_so_far",
        "tests/sim/test_stream.py::test_record_every_and_the_disk_are_checked_in_one_line",
        "tests/sim/test_realistic.py::test_a_bad_hardware_value_is_one_line_naming_the_key",
        "tests/test_docs_site.py::test_every_page_is_built",
        "tests/test_doc_commands.py::test_every_shell_command_in_the_docs_runs",
        "tests/fuzzy/test_fuzzy_output_range.py::"
        "test_the_range_bounds_skfuzzy_on_a_grid_and_is_reached",
        "tests/fuzzy/test_fuzzy_centroid.py::test_random_systems_match_skfuzzy",
        "tests/fuzzy/test_fuzzy_centroid.py::test_paper_systems_match_skfuzzy",
        "tests/fuzzy/test_fuzzy_centroid.py::test_centroid_matches_fine_integral",
        "tests/test_interrupts.py::test_a_worker_dies_when_its_parent_is_killed",
        "tests/teleop/test_signals.py::test_a_signal_saves_the_recording",
        "tests/test_fuzz_parsers.py::test_scenario_files",
        "tests/test_fuzz_parsers.py::test_tune_options",
        "tests/experiments/test_sweep_limits.py::test_a_tuning_budget_is_counted_before_the_study",
        "tests/experiments/test_shared_study.py::"
        "test_the_trial_of_a_killed_process_is_failed_at_once_and_a_silent_one_after_the_grace",
        "tests/test_fuzz_parsers.py::test_operator_csv",
        "tests/test_fuzz_parsers.py::test_websocket_device_messages",
        "tests/test_fuzz_parsers.py::test_udp_datagrams",
        "tests/scene/test_scene.py::test_decimated_meshes_keep_the_models_shape",
        "tests/teleop/test_cli.py::test_the_start_line_says_where_the_loop_runs",
        "tests/test_cli.py::test_a_recorded_operator_runs_for_its_recording",
        "tests/test_cli.py::test_the_default_fuzzy_run_tunes_its_gains",
        "tests/test_wheel.py::test_the_installed_wheel_runs_from_any_folder",
        # 2 s or more (pytest --durations=0 of the whole suite, 2026-12-24)
        "tests/experiments/test_compare.py::test_compare_end_to_end",
        "tests/mujoco/test_mujoco_experiments.py::"
        "test_a_sweep_on_mujoco_writes_the_analytic_sweeps_files_and_columns",
        "tests/mujoco/test_mujoco_experiments.py::"
        "test_a_tuning_on_mujoco_runs_its_held_out_operators_on_the_engine",
        "tests/experiments/test_ik_precision.py::test_ik_check_end_to_end",
        "tests/fuzzy/test_fuzzy_equal_gauss.py::test_sweep_matches_fine_integral",
        "tests/sim/test_grip.py::test_bad_grip_values_are_refused_with_exit_2",
        "tests/sim/test_stream.py::test_running_metrics_equal_run_metrics",
        "tests/teleop/test_hostile_clients.py::"
        "test_pages_that_vanish_with_a_reset_do_not_end_the_stream",
        "tests/teleop/test_loop_process.py::test_the_loop_process_dies_with_its_parent",
        "tests/teleop/test_token.py::test_a_watching_page_cannot_write_page_stats",
        "tests/teleop/test_token.py::test_without_the_token_a_page_may_only_watch",
        "tests/test_commands_out.py::test_ik_check_refuses_another_run_and_overwrites_it",
        "tests/test_doc_commands.py::test_every_python_example_in_the_docs_runs",
        "tests/test_fuzz_parsers.py::test_fis_files",
        "tests/test_fuzz_parsers.py::test_operator_specs",
        "tests/test_fuzz_parsers.py::test_set_overrides",
        "tests/test_fuzz_parsers.py::test_udp_numbers_never_stop_the_loop",
        "tests/test_fuzz_parsers.py::test_websocket_numbers_reach_the_shared_slot_whole",
        "tests/test_import_rules.py::test_no_module_uses_another_modules_private_names",
        # 2 s or more in the fast tier's own run (its -m with --durations=0, 2026-12-24), a
        # module fixture's set-up counted with the tests that share it
        "tests/test_tiers.py::test_every_slow_name_and_marked_file_is_collected",
        "tests/test_tiers.py::test_the_fast_tier_leaves_out_the_slow_and_the_heavy",
        "tests/test_docs_site.py::test_number_markers_reach_the_pages_whole_and_hidden",
        "tests/test_docs_site.py::test_api_math_and_references_are_rendered",
        "tests/experiments/test_reproduce.py::test_report_and_figures_exist",
        "tests/experiments/test_reproduce.py::test_the_report_is_fit_to_print_and_says_it_is_quick",
        "tests/experiments/test_reproduce.py::test_summary_holds_finite_numbers",
        "tests/experiments/test_reproduce.py::test_the_phases_account_for_the_wall_time",
        "tests/experiments/test_reproduce.py::test_the_realistic_follower_is_compared_the_same_way",
        "tests/experiments/test_reproduce.py::"
        "test_outcomes_come_first_and_no_statistic_pairs_an_incomplete_run",
        "tests/experiments/test_reproduce.py::"
        "test_the_report_shows_every_operators_outcome_and_the_controls",
        "tests/experiments/test_reproduce.py::"
        "test_the_contact_section_runs_two_short_runs_on_mujoco_or_says_why_not",
        "tests/mujoco/test_mujoco_loss_criteria.py::"
        "test_a_massless_balls_margin_is_the_closed_form_of_the_palms_tilt",
        "tests/experiments/test_compare.py::test_compare_pairs_every_headline_metric",
        "tests/sim/test_simulate_cli.py::"
        "test_in_a_process_of_its_own_bad_input_is_one_line_and_exit_2",
        "tests/experiments/test_carryover.py::"
        "test_a_ranking_that_depends_on_the_operator_gives_an_interval_around_its_value",
        "tests/test_fuzz_parsers.py::test_sweep_files",
        "tests/test_fuzz_parsers.py::test_space_files",
        "tests/experiments/test_sweep_limits.py::"
        "test_a_line_whose_value_never_completed_is_drawn_with_a_gap",
        "tests/experiments/test_shared_study.py::"
        "test_a_second_process_opening_the_study_leaves_the_first_ones_trial_running",
        "tests/test_import_rules.py::test_every_allowed_use_still_exists",
    }
)


def _function_id(item: pytest.Item) -> str:
    """``tests/x.py::test_name`` of an item, without its parametrisation."""
    return item.nodeid.split("[", 1)[0]


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark the tiers, then move the audit to the front of the run (if it was collected) and
    the tests that compile nothing to the head of the other worker's first chunk."""
    for item in items:
        for prefix, marker in FILE_MARKERS.items():
            if item.nodeid.startswith(prefix):
                item.add_marker(marker)
        if _function_id(item) in SLOW:
            item.add_marker("slow")
    first = [item for item in items if item.nodeid.endswith(AUDIT)]
    rest = [item for item in items if item not in first]
    if not first:
        items[:] = rest
        return
    beside = [item for item in rest if item.nodeid.startswith(BESIDE_AUDIT)]
    rest = [item for item in rest if not item.nodeid.startswith(BESIDE_AUDIT)]
    # xdist's load scheduling first sends each worker a chunk of consecutive items, an eighth
    # of the suite with two workers: the audit heads the first chunk, the tests that compile
    # nothing head the second, so the other worker runs them while the audit compiles.
    workers = getattr(config, "workerinput", {}).get("workercount", 1)
    chunk = max(len(items) // workers // 4, 2)
    head = rest[: chunk - 1]
    items[:] = first + head + beside + rest[len(head) :]


@pytest.fixture(scope="session")
def paper() -> Scenario:
    """The paper's scenario as shipped."""
    return load_scenario(PAPER)


@dataclass(frozen=True)
class CliRun:
    """What a command line returned and printed (the fields of a finished process's)."""

    returncode: int
    stdout: str
    stderr: str


@pytest.fixture
def cli(capsys: pytest.CaptureFixture[str]) -> Callable[..., CliRun]:
    """``bimanual ARGS...`` in this process: its exit status and what it printed.

    An exception that :func:`bimanual.cli.main` lets through (a traceback, in a process of its
    own) fails the test that ran it.
    """

    def run(*argv: str) -> CliRun:
        capsys.readouterr()
        code = main(list(argv))
        printed = capsys.readouterr()
        return CliRun(code, printed.out, printed.err)

    return run
