"""The run directory: metrics.json, timeseries.npz (described in timeseries.json), the
resolved scenario, and the figures that the caller draws into it.

A run directory appears complete or not at all. :class:`RunDirectory` checks the place
before the run starts (so a read-only or occupied ``--out`` is refused before minutes of
simulation, not after), stages every file in a hidden sibling directory, and renames that
into place only once all are written. An interrupted or failed write leaves the previous
state: no directory, or the one that was there.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

import yaml

from ..scenario.build import Setup
from ..scenario.loader import to_mapping
from .json_safe import json_safe
from .runner import RunResult
from .series_doc import DESCRIPTION_FILE, run_description

__all__ = ["Draw", "OutputError", "RunDirectory", "write_run"]

Draw = Callable[[Path], object]
"""What draws a run's figures into the folder it is given (a command, or
:meth:`coopmj.api.Run.save`, passes one built by the figures package); this module draws
nothing itself and never imports matplotlib."""

SPOOL_FOLDER = ".series"
"""The staging directory's folder for a recorder's spool (:attr:`RunDirectory.spool`)."""


class OutputError(ValueError):
    """The run directory cannot be written where asked; the message names the path."""


class RunDirectory:
    """A run directory at ``path``, written atomically (see the module docstring).

    Parameters
    ----------
    path
        Where the run directory goes. It may be missing or an empty directory; one that holds
        files is replaced only with ``force``.
    force
        Replace a non-empty directory at ``path`` (only once the new one is fully written).

    Raises
    ------
    OutputError
        ``path`` is a file, a non-empty directory without ``force``, or its parent cannot be
        created or written.
    """

    def __init__(self, path: Path, *, force: bool = False):
        self.path = Path(path)
        if self.path.is_symlink() or (self.path.exists() and not self.path.is_dir()):
            raise OutputError(f"{self.path} exists and is not a directory")
        if self.path.is_dir() and any(self.path.iterdir()) and not force:
            raise OutputError(
                f"{self.path} is not empty; allowed: a new or empty directory (--force replaces it)"
            )
        parent = self.path.absolute().parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            self._staging: Path | None = Path(
                tempfile.mkdtemp(prefix=f".{self.path.name}.partial-", dir=parent)
            )
        except OSError as exc:
            raise OutputError(f"cannot write in {parent}: {exc.strerror}") from None

    def write(self, setup: Setup, result: RunResult, *, figures: Draw | None = None) -> Path:
        """Write every file into the staging directory, then move it to :attr:`path`.

        Parameters
        ----------
        setup
            The built scenario that was run.
        result
            What :func:`coopmj.sim.runner.simulate` returned (also for a run that stopped
            early: what it recorded).
        figures
            Called with the staging directory once the other files are in it, to draw the
            figures there (:data:`Draw`); None: no figures.

        Returns
        -------
        Path
            :attr:`path`, now complete.

        Raises
        ------
        OutputError
            A file could not be written (the message names it); nothing is left behind.
        """
        return self.write_files(lambda staging: _write_files(staging, setup, result, figures))

    @property
    def spool(self) -> Path:
        """A folder in the staging directory for a recorder's spool
        (:func:`coopmj.sim.runner.simulate`'s ``spool``): removed before the directory is
        moved into place, with the rest on :meth:`discard`."""
        return self.staging / SPOOL_FOLDER

    @property
    def staging(self) -> Path:
        """The hidden directory the files are written into until :meth:`write_files` moves
        it into place (``compare --out`` fills it row by row before that)."""
        if self._staging is None:
            raise RuntimeError("this run directory was already written or discarded")
        return self._staging

    def write_files(self, fill: Callable[[Path], object]) -> Path:
        """Call ``fill(staging)`` to write the (remaining) files, then move the staging
        directory to :attr:`path`; on any error or interrupt nothing reaches it.

        Raises
        ------
        OutputError
            A file could not be written (the message names it); nothing is left behind.
        """
        staging = self.staging
        try:
            fill(staging)
            self._move_into_place(staging)
        except OSError as exc:
            self.discard()
            raise OutputError(f"cannot write {exc.filename or self.path}: {exc.strerror}") from None
        except BaseException:  # an interrupt while writing: leave nothing half-written
            self.discard()
            raise
        self._staging = None
        return self.path

    def discard(self) -> None:
        """Remove the staging directory (nothing reaches :attr:`path`)."""
        if self._staging is not None:
            shutil.rmtree(self._staging, ignore_errors=True)
            self._staging = None

    def _move_into_place(self, staging: Path) -> None:
        # rename() is atomic on one file system, and staging is a sibling of path. A
        # directory that is there (empty, or forced) is first moved aside, so that at
        # every instant path is either the old run or the new one.
        if (staging / SPOOL_FOLDER).exists():  # saved into the npz; must not reach path
            shutil.rmtree(staging / SPOOL_FOLDER)  # an OSError: write_files' one-line error
        give_usual_mode(staging)
        old = None
        if self.path.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{self.path.name}.old-", dir=staging.parent))
            os.rename(self.path, old / "run")
        os.rename(staging, self.path)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)


def give_usual_mode(path: Path) -> None:
    """The permissions a new file or directory would have had under the user's umask:
    mkdtemp makes its staging directory private (0700), which a finished run directory (or
    an export's csv directory, staged the same way) must not keep."""
    umask = os.umask(0)
    os.umask(umask)  # reading the umask means setting it; put it straight back
    os.chmod(path, (0o777 if path.is_dir() else 0o666) & ~umask)


def _write_files(out: Path, setup: Setup, result: RunResult, figures: Draw | None) -> None:
    (out / "scenario.yaml").write_text(yaml.safe_dump(to_mapping(setup.scenario), sort_keys=False))
    result.timeseries.save(out / "timeseries.npz")
    description = run_description(result.timeseries)  # what each array is, beside it
    (out / DESCRIPTION_FILE).write_text(json.dumps(description, indent=2) + "\n")
    (out / "metrics.json").write_text(json.dumps(json_safe(result.metrics), indent=2) + "\n")
    if figures is not None:
        figures(out)


def write_run(
    out: Path,
    setup: Setup,
    result: RunResult,
    *,
    figures: Draw | None = None,
    force: bool = False,
) -> Path:
    """Write a run directory, atomically (:class:`RunDirectory`).

    Parameters
    ----------
    out
        The directory: ``scenario.yaml`` (every default filled in), ``timeseries.npz``
        with its description ``timeseries.json``, ``metrics.json`` and, with ``figures``, the
        figures. Missing or empty, or replaced with ``force``.
    setup
        The built scenario that was run.
    result
        What :func:`coopmj.sim.runner.simulate` returned (also for a run that diverged).
    figures
        Draws the figures into the directory before it is moved into place (:data:`Draw`);
        None: no figures.
    force
        Replace a non-empty directory at ``out``.

    Returns
    -------
    Path
        ``out``.
    """
    return RunDirectory(out, force=force).write(setup, result, figures=figures)
