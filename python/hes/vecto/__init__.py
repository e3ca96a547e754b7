"""VECTO interoperability: read VECTO's job and component files (files), its declaration tables
(declaration), turn a declaration job into native vehicle files, one per mission and loading
(importer), and compare HES with VECTO's own results (compare)."""
from . import compare, declaration, files, importer
from .importer import ImportedRun, load_job, write_imported

__all__ = ["compare", "declaration", "files", "importer", "ImportedRun", "load_job", "write_imported"]


def mission_cycle(path):
    """A VECTO distance-based cycle (.vdri, e.g. declaration/MissionCycles/LongHaul.vdri) as the
    cycle object hes.simulate and PreparedVehicle.simulate take (the same as hes.load_cycle)."""
    from ..api import load_cycle

    return load_cycle(path)[0]


__all__ += ["mission_cycle"]

from . import mission_compare, run, run_cli  # noqa: E402  (hes vecto run, compare --missions)
from .mission_compare import compare_missions  # noqa: E402
from .run import JobRun, run_job  # noqa: E402

__all__ += ["mission_compare", "run", "run_cli", "compare_missions", "JobRun", "run_job"]
