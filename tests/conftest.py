"""Shared fixtures, the ``--controller-config`` option and the test tiers.

Every test gets exactly one tier marker (registered in ``pyproject.toml``; ``make test`` runs
them all, ``make test ARGS="-m unit"`` is the fast loop):

* ``unit``: nothing steps the physics (pure logic, synthetic data, option checks, compiling
  or posing the model);
* ``sim``: steps the MuJoCo simulation (rollouts, studies, logs of real walks);
* ``acceptance``: ``tests/acceptance/``, the headline figures of the controller configuration
  given by ``--controller-config PATH`` (default: the shipped tuned one).

A test's tier, first match wins: its own ``unit``/``sim``/``acceptance`` marker; a test
under ``tests/acceptance/``; a test that uses a fixture of :data:`SIM_FIXTURES` (they walk
the robot once per module); its module's entry in :data:`MODULE_TIERS` (the module's tier
and the tests of the other tier); ``sim`` for a module not listed yet.

``unit`` is enforced, not trusted: a ``unit`` test during whose setup or call anything calls
``mujoco.mj_step`` fails and names this file. (Physics in a subprocess or a worker process is
not seen; the tests that do that are listed as ``sim`` by reading them.)
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from importlib import resources
from pathlib import Path
from typing import Any, Final

import mujoco
import pytest

from ca_biped.control.config import DEFAULT_CONFIG_FILE, load_controller_config
from ca_biped.exceptions import ConfigError
from ca_biped.sim.model import build_model

TIERS: Final = ("unit", "sim", "acceptance")
_TESTS_DIR: Final = Path(__file__).resolve().parent
_ACCEPTANCE_DIR: Final = _TESTS_DIR / "acceptance"

#: Module fixtures that walk the robot: every test using one is ``sim``.
SIM_FIXTURES: Final = frozenset(
    {
        "ca_log",  # test_mcap_log.py
        "finished",  # test_log_reader.py
        "long_walk",  # test_controller.py
        "short_log",  # test_gait_cycles.py
        "spied",  # test_log_reader.py
    }
)

_NONE: Final[frozenset[str]] = frozenset()

#: Module -> (tier of its tests, names of its test functions that have the other tier).
#: Sorted by timing every test with a counter on ``mujoco.mj_step``, then by reading the
#: tests that run physics in other processes.
MODULE_TIERS: Final[dict[str, tuple[str, frozenset[str]]]] = {
    "test_ca.py": ("unit", _NONE),
    "test_controller_config.py": ("unit", _NONE),
    "test_elm.py": ("unit", _NONE),
    "test_fall.py": ("unit", _NONE),
    "test_floquet.py": ("unit", _NONE),  # Garcia's simplest walker, integrated by scipy
    "test_gait_events.py": ("unit", _NONE),
    "test_layout.py": ("unit", _NONE),
    "test_mcap_fast.py": ("unit", _NONE),
    "test_metrics.py": ("unit", _NONE),
    "test_model.py": ("unit", _NONE),  # compiles and poses the model, never steps it
    "test_model_selection.py": ("unit", _NONE),
    "test_preprocessing.py": ("unit", _NONE),
    "test_reference.py": ("unit", _NONE),
    "test_scheduler.py": ("unit", _NONE),
    "test_training_set.py": ("unit", _NONE),  # its rollouts fail at loading, before a step
    "test_error_analysis.py": ("unit", _NONE),
    "test_events.py": ("unit", _NONE),
    "test_formats.py": ("unit", _NONE),
    "test_names.py": ("unit", _NONE),
    "test_sections.py": ("unit", _NONE),
    "test_stability_figures.py": ("unit", _NONE),
    "test_stick_diagram.py": ("unit", _NONE),
    "test_style.py": ("unit", _NONE),
    "test_gait_cycles.py": ("unit", _NONE),  # but short_log
    "test_bench.py": ("sim", _NONE),
    "test_gait_floquet.py": (
        "sim",
        frozenset({"test_empirical_floquet_recovers_a_known_linear_map"}),
    ),
    "test_pushes.py": ("sim", frozenset({"test_push_arguments_are_checked"})),
    "test_sweeps.py": ("sim", _NONE),  # sweeps walk in worker processes
    "test_resume.py": ("sim", _NONE),
    "test_stride_map.py": ("sim", _NONE),
    "test_walks.py": ("sim", frozenset({"test_bad_stride_counts_raise"})),
    "test_plots.py": ("sim", _NONE),  # its module fixtures log real walks
    "test_ground_reaction_figure.py": ("sim", _NONE),  # its fixtures log walks; peaks: unit
    "test_stability.py": ("sim", _NONE),
    "test_classify.py": (
        "sim",  # its module fixtures run the dataset command's rollouts in worker processes
        frozenset(
            {
                "test_bad_options",
                "test_dataset_command_names_a_bad_worker_count",
                "test_jobs_is_a_deprecated_alias_of_workers",
                "test_no_logs_is_an_error",
            }
        ),
    ),
    "test_cli_validation_offline.py": (
        "unit",
        frozenset({"test_report_figures_of_an_oddly_named_log_stay_inside_out"}),
    ),
    "test_cli.py": (
        "sim",  # the signal tests walk in a subprocess
        frozenset(
            {
                "test_bad_options_exit_2_with_one_line",
                "test_help_states_the_log_rate_used_and_the_shared_options",
                "test_progress_bar_draws_on_percent_changes",
                "test_read_only_output_directory",
                "test_subcommand_table",
                "test_unwritable_output_directory",
                "test_usage_errors_exit_2",
            }
        ),
    ),
    "test_controller.py": (
        "unit",
        frozenset(
            {
                "test_restarts_from_a_snapshot_are_bit_identical",
                "test_slope_estimate_from_the_feet_follows_the_floor",
            }
        ),
    ),
    "test_log_reader.py": (
        "unit",
        frozenset(
            {
                "test_an_active_file_is_read_in_salvage_mode",
                "test_phase_codes_follow_the_last_phase_message",
            }
        ),
    ),
    "test_loop.py": ("sim", frozenset({"test_the_budget_must_be_given_once"})),
    "test_mcap_log.py": (
        "unit",
        frozenset(
            {
                "test_file_structure_through_the_mcap_reader",
                "test_identical_runs_give_byte_identical_files",
                "test_joint_states_name_the_six_joints",
                "test_scene_draws_every_geom_and_a_tilted_floor",
                "test_tf_carries_body_poses_with_foxglove_quaternion_order",
            }
        ),
    ),
    "test_rollout.py": (
        "sim",
        frozenset(
            {
                "test_bad_options_raise_config_error_naming_the_field",
                "test_config_error_is_a_value_error",
                "test_default_options_are_valid",
                "test_log_interval_is_exact_when_the_rates_divide",
                "test_log_interval_is_the_nearest_whole_number_of_control_ticks",
                "test_log_rate_above_control_rate_is_rejected",
                "test_make_controller_returns_a_gait_controller",
            }
        ),
    ),
    "test_simulation.py": (
        "sim",
        frozenset(
            {
                "test_bad_push",
                "test_bad_state_shape",
                "test_named_joint_access",
                "test_slope_tilts_the_ground_normal",
                "test_sloped_floor_supports_the_standing_walker",
                "test_unknown_joint_lists_valid_names",
            }
        ),
    ),
    "test_tuning.py": (
        "sim",
        frozenset(
            {
                "test_bounds_around_clip_to_the_ranges",
                "test_slope_objective_rejects_a_slope_outside_the_model_range",
                "test_slope_search_validates_its_inputs",
                "test_tune_command_refuses_to_overwrite_and_bad_strides",
            }
        ),
    ),
}


def _tier_of(item: pytest.Item) -> str:
    own = [tier for tier in TIERS if item.get_closest_marker(tier) is not None]
    if own:
        return own[0]
    path = Path(str(item.path)).resolve()
    if _ACCEPTANCE_DIR in path.parents:
        return "acceptance"
    if SIM_FIXTURES.intersection(getattr(item, "fixturenames", ())):
        return "sim"
    entry = MODULE_TIERS.get(path.name)
    if entry is None:
        return "sim"  # not sorted yet: assume it simulates
    tier, others = entry
    name = getattr(item, "originalname", item.name)
    if name in others:
        return "sim" if tier == "unit" else "unit"
    return tier


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--controller-config",
        metavar="PATH",
        default=None,
        help=(
            "controller configuration file the acceptance tests run "
            f"(default: the shipped ca_biped/data/{DEFAULT_CONFIG_FILE})"
        ),
    )


def pytest_configure(config: pytest.Config) -> None:
    # A bad --controller-config is one usage error before any test, not an error per test.
    if config.getoption("--controller-config") is not None:
        try:
            load_controller_config(_controller_config_path(config))
        except ConfigError as exc:
            raise pytest.UsageError(f"--controller-config: {exc}") from exc


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        tier = _tier_of(item)
        if item.get_closest_marker(tier) is None:
            item.add_marker(getattr(pytest.mark, tier))


# ----------------------------------------------------------------------------- unit guard

_steps = [0]  # mj_step calls so far in this process
_START_KEY: Final = pytest.StashKey[int]()  # _steps when a test's setup began
_stock_mj_step: Callable[..., Any] = mujoco.mj_step


def _counting_mj_step(*args: Any, **kwargs: Any) -> Any:
    _steps[0] += 1
    return _stock_mj_step(*args, **kwargs)


# Installed for the whole session: a Python call around each mj_step call (one per control
# tick, each several physics steps), far below the step's own cost; results are unchanged.
mujoco.mj_step = _counting_mj_step


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_setup(item: pytest.Item) -> Generator[None, None, None]:
    item.stash[_START_KEY] = _steps[0]  # module fixtures set up here count too
    yield


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(
    item: pytest.Item, call: pytest.CallInfo[None]
) -> Generator[None, Any, None]:
    outcome = yield
    report = outcome.get_result()
    if report.when != "call" or not report.passed or item.get_closest_marker("unit") is None:
        return
    calls = _steps[0] - item.stash.get(_START_KEY, _steps[0])
    if calls:
        report.outcome = "failed"
        report.longrepr = (
            f"{item.nodeid} is a unit test but called mujoco.mj_step {calls} time(s); "
            "mark it sim (tests/conftest.py: MODULE_TIERS or SIM_FIXTURES)"
        )


# ----------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="session")
def biped_model() -> mujoco.MjModel:
    """The default biped model, compiled once."""
    return build_model()


@pytest.fixture(scope="session")
def controller_config_path(pytestconfig: pytest.Config) -> Path:
    """The configuration under test: ``--controller-config PATH`` or the shipped default."""
    return _controller_config_path(pytestconfig)


def _controller_config_path(config: pytest.Config) -> Path:
    given = config.getoption("--controller-config")
    if given is None:
        return Path(str(resources.files("ca_biped") / "data" / DEFAULT_CONFIG_FILE))
    return Path(given).expanduser().resolve()
