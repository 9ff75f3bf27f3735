"""Design studies: designs of experiments over a model's parameters, inputs and options,
run serially, on a local process pool or on a Dask cluster, with progress, incremental
saving, resume, failure rows and one tidy table of results.

Uses only the kernel. Dask is optional (the extra ``hydrocomp[distributed]``).
"""

from .design import Design, Factor, from_points, grid, latin_hypercube, sobol
from .executors import (
    DISTRIBUTED_EXTRA,
    DaskExecutor,
    Executor,
    ProcessExecutor,
    SerialExecutor,
    make_executor,
)
from .models import CompiledModels
from .progress import Progress, progress_settings, track
from .study import RUN_COLUMNS, Outcome, Study, StudyResult, load_results, run_study

__all__ = [
    "DISTRIBUTED_EXTRA", "RUN_COLUMNS", "CompiledModels", "DaskExecutor", "Design",
    "Executor", "Factor", "Outcome", "ProcessExecutor", "Progress", "SerialExecutor", "Study",
    "StudyResult", "from_points", "grid", "latin_hypercube", "load_results", "make_executor",
    "progress_settings", "run_study", "sobol", "track",
]
