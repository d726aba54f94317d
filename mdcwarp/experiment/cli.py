"""What the experiment scripts share on the command line: user errors as one line.

A bad file, an unknown marker, a bad value, a missing device or a mistyped key is the user's to
fix, so the script prints ``error: <message>`` on stderr and exits with status 2; the traceback
is for developers (``HYDRA_FULL_ERROR=1``, Hydra's own switch, which the scripts pass in as
``full_traceback``). Errors Hydra finds in the command line itself, before the job starts, are
folded into the same one line.

    cli = CommandLine(full_traceback=...)   # True where HYDRA_FULL_ERROR=1 (the script reads it)

    @hydra.main(...)
    def main(cfg):
        with cli.job():
            run_track(...)

    if __name__ == "__main__":
        with cli:
            main()
"""

from __future__ import annotations

import logging
import sys
from contextlib import contextmanager, nullcontext

__all__ = ["USAGE_ERROR", "CommandLine", "one_line", "job_number", "job_threads", "threads_share", "blas_threads"]

USAGE_ERROR = 2
"""Exit status of a run stopped by a user error (as argparse and most Unix tools use)."""

_HYDRA_HINT = "Set the environment variable HYDRA_FULL_ERROR=1 for a complete stack trace."


def _user_error_types() -> tuple:
    from omegaconf.errors import OmegaConfBaseException

    return ValueError, FileNotFoundError, IsADirectoryError, ImportError, OmegaConfBaseException


def one_line(text: str) -> str:
    """``error: `` and the message on one line (OmegaConf and Hydra spread theirs over several)."""
    return "error: " + (" ".join(text.replace(_HYDRA_HINT, "").split()) or "the command line was refused")


class _HeldStderr:
    """stderr that holds what is written until the run starts (then passes everything through):
    the job begins, or Hydra logs its first record (a multirun launching its jobs)."""

    def __init__(self, real):
        self.real, self.held, self.passing = real, [], False

    def write(self, s):
        if not self.passing and s.startswith("["):  # a log record: the run has begun
            self.release()
        if self.passing:
            return self.real.write(s)
        self.held.append(s)
        return len(s)

    def flush(self):
        if self.passing:
            self.real.flush()

    def release(self):
        if not self.passing:
            self.passing = True
            self.real.write("".join(self.held))
            self.held = []

    def __getattr__(self, name):
        return getattr(self.real, name)


class CommandLine:
    """Context of one script run: see the module docstring."""

    def __init__(self, full_traceback: bool = False):
        self.full_traceback = bool(full_traceback)
        self._stderr: _HeldStderr | None = None

    def __enter__(self):
        if not self.full_traceback:
            self._stderr = _HeldStderr(sys.stderr)
            sys.stderr = self._stderr
        return self

    def __exit__(self, kind, exc, tb):
        held = self._stderr
        if held is None:
            return False
        sys.stderr = held.real
        text = "".join(held.held)
        if kind is SystemExit and not held.passing and exc.code not in (0, None) and "Traceback" not in text:
            # Hydra refused the command line (bad override, unknown group option) before the run
            print(one_line(text), file=sys.stderr, flush=True)
            sys.exit(USAGE_ERROR)
        held.release()
        return False

    def __getstate__(self):  # the parallel launchers pickle the task function, and this with it
        return {"full_traceback": self.full_traceback, "_stderr": None}

    @contextmanager
    def job(self, number: int | None = None):
        """The job's body: output passes through from here; a user error ends it as one line.
        ``number``: the job's number in a multirun, put in front of its log lines (parallel jobs'
        lines interleave)."""
        if self._stderr is not None:
            self._stderr.release()
        tag = _JobTag(number) if number is not None else None
        if tag is not None:
            logging.getLogger("mdcwarp").addFilter(tag)
        try:
            yield
        except _user_error_types() as e:
            if self.full_traceback:
                raise
            print(one_line((f"job {number}: " if number is not None else "") + (str(e) or type(e).__name__)),
                  file=sys.stderr, flush=True)
            sys.exit(USAGE_ERROR)
        finally:
            if tag is not None:
                logging.getLogger("mdcwarp").removeFilter(tag)


class _JobTag(logging.Filter):
    """Puts "job N: " in front of every mdcwarp log message."""

    def __init__(self, number: int):
        super().__init__()
        self.prefix = f"job {number}: "

    def filter(self, record: logging.LogRecord) -> bool:
        if not str(record.msg).startswith(self.prefix):
            record.msg = self.prefix + str(record.msg)
        return True


def job_number() -> int | None:
    """The running Hydra job's number in a multirun, else None (a single run needs no tag)."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    hc = HydraConfig.get()
    return int(hc.job.num) if hc.mode == RunMode.MULTIRUN else None


def job_threads() -> int | None:
    """CPU threads for the running Hydra job's trial axis where ``solver.threads`` is not set: in a
    multirun, the job's share of the cores (:func:`threads_share`); None for a single run (every
    available core)."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from .._warp import available_cores

    hc = HydraConfig.get()
    if hc.mode != RunMode.MULTIRUN:
        return None
    return threads_share(available_cores(), dict(hc.launcher))


def threads_share(cores: int, launcher: dict) -> int | None:
    """The cores of one job among a multirun's jobs that run at once (``SimSettings.threads``'
    default would give each all of them): joblib's ``n_jobs`` processes split them evenly; a
    submitit job gets its ``cpus_per_task`` (on Slurm its affinity mask says the same). None for a
    launcher that names no share (the basic launcher runs one job at a time)."""
    if launcher.get("cpus_per_task") is not None:
        return max(1, min(cores, int(launcher["cpus_per_task"])))
    if launcher.get("n_jobs") is not None:
        n = int(launcher["n_jobs"])
        at_once = n if n > 0 else max(1, cores + 1 + n)  # joblib: -1 = every core, -2 = all but one, ...
        return max(1, cores // at_once)
    return None


def blas_threads(limit: int | None):
    """A context in which numpy's and scipy's BLAS run on at most ``limit`` threads (None: as they are). A
    multirun's parallel jobs each get their share of the cores for Warp's threads; their BLAS
    (the subject fit's least squares) would still start a thread per core in every job, and those
    threads spin against each other's (joblib's launcher limits it itself, submitit's does not)."""
    if limit is None:
        return nullcontext()
    import scipy.linalg  # noqa: F401, PLC0415 (scipy's own BLAS, loaded now so that the limit covers it)
    from threadpoolctl import threadpool_limits  # noqa: PLC0415 (multiruns only)

    return threadpool_limits(limits=max(1, int(limit)), user_api="blas")
