"""Validation suite against thesis chapter 5 (issue S7): scenarios -> closed-loop runs -> indices -> report.

Every run is an in-process lockstep loop (:mod:`corhda_eval.closed_loop`) of the
corhda_hw_sim plant under a declared mismatch profile and the corhda_control core; the
scenarios are the YAML files of ``scenarios/validation/`` (geometry the thesis only draws is
written down there as assumptions), the thesis numbers compared against are in
``scenarios/validation/thesis_tables.yaml`` (each table cited). Sections:

``bench``         two-winch bench, Tables 5.12-5.15 and the fast moves of Fig. 5.17
``paths``         CORHDA paths 1-5, Table 5.16 tests, Tables 5.18-5.37 (HC-e, IKC, variants)
``table_5_17``    IKC with f'_min = 50 N on tests 31, 32
``max_dynamics``  EE-1 on the symmetry plane, 6.8/153 -> 8.8/255 (section 5.3.3)
``benchmark``     the 100 picks/min cycle (planner.benchmark_cycle, EE-1)
``limits``        the benchmark cycle scaled in time: fastest cycle with every cable >= 20 N
``demo``          the live demo's cycles in process: the "cable 6 slack or broken" stop
``accuracy``      the 71-point grid, 3 repetitions, Table 5.38
``sensitivity``   cable EA, pulley radius, EE inertia, friction, stiction, J_D

In parts: :mod:`~corhda_eval.validation.scenarios` (the scenario files, section and kind names,
derived plant profiles), :mod:`~corhda_eval.validation.trajectories` (what each scenario runs),
:mod:`~corhda_eval.validation.runners` (the runs; ``run_suite(options)`` runs the selected sections and
returns a :class:`SuiteResult`), :mod:`~corhda_eval.validation.plots` (the PNGs) and
:mod:`~corhda_eval.validation.markdown` (``write_report(result, path)`` writes docs/validation.md and
the PNGs). This package re-exports the names its users call. The command line is ``corhda validate``
(corhda_tools.validation_cli).
"""

from corhda_eval.validation.markdown import write_report
from corhda_eval.validation.runners import Log, SuiteOptions, SuiteResult, run_bench_case, run_path_test, run_suite
from corhda_eval.validation.scenarios import (
    DEFAULT_CONTROLLERS,
    SECTIONS,
    ValidationError,
    derive_profile,
    load_yaml,
    sensitivity_changes,
)
from corhda_eval.validation.trajectories import (
    bench_motion,
    benchmark_trajectories,
    grid_points,
    path_test_trajectory,
    triangle_wave,
)

__all__ = [
    "DEFAULT_CONTROLLERS", "SECTIONS", "Log", "SuiteOptions", "SuiteResult", "ValidationError", "bench_motion",
    "benchmark_trajectories", "derive_profile", "grid_points", "load_yaml", "path_test_trajectory", "run_bench_case",
    "run_path_test", "run_suite", "sensitivity_changes", "triangle_wave", "write_report",
]
