"""Writing a run's output files safely: whole or not at all, as one set, with normal modes.

A run never mixes its files with an earlier run's: reporters write into a fresh staging
folder beside the output folder, which then replaces the output folder in two renames (no
stale picture beside a new failed report). A run never deletes a file it did not write: an
existing folder is taken over only when it is empty or holds exactly the files its previous
``report.json`` lists (a report without a ``files`` list vouches for itself only), and a
file that appears in it while the run computes is moved into the new folder, not deleted.
Only the files a reporter returns are kept (a failed reporter's partial file is removed).
Files and folders get the modes the user's umask gives (not the 0600 of temporary files).
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from workbench.errors import OutputError

#: the file whose presence marks a folder as a stressgeo run's, and which lists its files
REPORT = "report.json"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def normal_mode(path: Path, directory: bool = False) -> None:
    """Give path the mode a plainly created file (0666) or folder (0777) has under the umask."""
    os.chmod(path, (0o777 if directory else 0o666) & ~_umask())


def atomic_write(path: Path, write: Callable[[Path], None]) -> Path:
    """Call write(tmp) on a temporary file beside path, then move it into place, so a
    failure never leaves a half-written file (and never clobbers the previous one)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        normal_mode(Path(tmp))
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def atomic_write_text(path: Path, text: str) -> Path:
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def _previous_files(outdir: Path) -> set[str] | None:
    """Names the previous run's report lists (itself included); None when there is none."""
    try:
        rep = json.loads((outdir / REPORT).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(rep, dict) or "stressgeo" not in rep:
        return None
    files = rep.get("files")
    if not isinstance(files, list):  # a report that lists no files vouches for itself only
        return {REPORT}
    return {str(f) for f in files} | {REPORT}


def foreign_files(outdir: Path) -> list[str]:
    """Names in outdir that its previous report does not list (all of them without one)."""
    try:
        entries = sorted(p.name for p in Path(outdir).iterdir())
    except FileNotFoundError:
        return []
    known = _previous_files(Path(outdir)) or set()
    return [e for e in entries if e not in known]


def check_output_dir(outdir: Path, key: str = "[output] dir") -> None:
    """Refuse, before anything is computed, an output folder the run could not replace.

    Raises OutputError when the path is a file, cannot be created or written, holds a
    ``report.json`` that is a folder, or holds files that are not a previous run's."""
    outdir = Path(outdir)
    where = f"output folder {str(outdir)!r} ({key})"
    if outdir.exists() and not outdir.is_dir():
        raise OutputError(f"{where} is a file, not a folder; choose another folder")
    if outdir.is_dir():
        report = outdir / REPORT
        if report.exists() and not report.is_file():
            raise OutputError(f"{where}: {REPORT} in it is not a file; remove it")
        try:
            entries = sorted(p.name for p in outdir.iterdir())
        except OSError as exc:
            raise OutputError(f"{where} cannot be listed ({exc.strerror})") from None
        if entries:
            foreign = foreign_files(outdir)
            if foreign:
                shown = ", ".join(foreign[:5]) + (", ..." if len(foreign) > 5 else "")
                raise OutputError(f"{where} holds files that are not from a stressgeo run "
                                  f"({shown}); a run replaces the whole folder and never "
                                  "deletes a file it did not write, so choose an empty or new "
                                  "folder (or move those files)")
    parent = outdir.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"{where} cannot be created: {str(parent)!r} is a file")
    try:  # a real probe: permission bits do not tell (root, read-only mounts, /proc)
        os.rmdir(tempfile.mkdtemp(prefix=".stressgeo-probe-", dir=parent))
    except OSError as exc:
        raise OutputError(f"{where} cannot be created or replaced: {str(parent)!r} is not "
                          f"writable ({exc.strerror})") from None


class StagedOutput:
    """A staging folder beside ``outdir`` that replaces it as a whole on :meth:`commit`."""

    def __init__(self, outdir: Path):
        self.outdir = Path(outdir).absolute()
        parent = self.outdir.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            self.path = Path(tempfile.mkdtemp(prefix=f".{self.outdir.name}.new-", dir=parent))
            normal_mode(self.path, directory=True)
        except OSError as exc:
            raise OutputError(f"output folder {str(self.outdir)!r} cannot be created "
                              f"({exc.strerror})") from None

    def final(self, path: Path) -> Path:
        """Where a file written into the staging folder ends up."""
        return self.outdir / Path(path).relative_to(self.path)

    def keep_only(self, written: list[Path]) -> None:
        """Remove from the staging folder what no reporter returned (a failed reporter's
        partial file), so the folder holds exactly what the report lists."""
        keep = {Path(p).resolve() for p in written}
        for path in sorted(self.path.rglob("*"), key=lambda p: len(p.parts), reverse=True):
            resolved = path.resolve()
            if resolved in keep or any(k.is_relative_to(resolved) for k in keep):
                continue
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path, ignore_errors=True)
            else:
                path.unlink(missing_ok=True)

    def commit(self) -> None:
        """Swap the staging folder in for the output folder (the old one is removed, but
        a file in it that the previous report does not list is moved into the new one)."""
        old, moved = None, []
        try:
            for name in foreign_files(self.outdir) if self.outdir.is_dir() else []:
                if (self.path / name).exists():
                    raise OutputError(f"output folder {str(self.outdir)!r}: {name!r} appeared "
                                      "in it during the run and is not a stressgeo file; it is "
                                      "left as it is and this run's files are not written")
                os.rename(self.outdir / name, self.path / name)   # kept, never deleted
                moved.append(name)
            if self.outdir.is_dir():
                old = Path(tempfile.mkdtemp(prefix=f".{self.outdir.name}.old-",
                                            dir=self.outdir.parent))
                os.rename(self.outdir, old / "run")
            os.rename(self.path, self.outdir)
        except (OSError, OutputError) as exc:
            if old is not None and (old / "run").exists() and not self.outdir.exists():
                os.rename(old / "run", self.outdir)  # put the previous run back
            for name in moved:   # and the files that were moved out of it
                if (self.path / name).exists() and self.outdir.is_dir():
                    os.rename(self.path / name, self.outdir / name)
            self.discard()
            if isinstance(exc, OutputError):
                raise
            raise OutputError(f"output folder {str(self.outdir)!r} cannot be replaced "
                              f"({exc.strerror})") from None
        finally:
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)

    def discard(self) -> None:
        shutil.rmtree(self.path, ignore_errors=True)
