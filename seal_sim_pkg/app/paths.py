"""Where a command's outputs go: checked before anything runs (docs/reliability.md).

* :func:`run_folder`: the folder ``DIR/NAME`` of one run must lie inside ``DIR`` (a name is never
  a path: ``../x``, ``.`` or a symbolic link out of ``DIR`` are refused) and be unused;
* :func:`check_out_dir`: an output folder must not lie inside a recorded bag (its splits and
  ``metadata.yaml`` belong to the recorder and the bag readers);
* :func:`check_output_file`: a file written at the end (``--junit``) must be writable now, not
  found unwritable after every scenario ran.

Each raises :class:`ParameterError` naming the option, the path and what is allowed.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

from ..interface.files import output_dir
from ..interface.paramspec import ParameterError

__all__ = ["bag_folder_of", "check_out_dir", "check_output_file", "check_run_folders", "run_folder"]


def _is_bag(folder: Path) -> bool:
    """A rosbag2 folder: its ``metadata.yaml`` or, while it records, its splits."""
    try:
        if (folder / "metadata.yaml").is_file():
            return True
        return any(folder.glob("*.mcap")) or any(folder.glob("*.db3"))
    except OSError:
        return False


def bag_folder_of(path: str | Path) -> Path | None:
    """The recorded bag that ``path`` is, or lies inside (None: it is not inside a bag)."""
    p = Path(path).absolute()
    for folder in (p, *p.parents):
        if folder.is_dir() and _is_bag(folder):
            return folder
    return None


def check_out_dir(path: str | Path, what: str = "--out") -> None:
    """Refuse an output folder that is, or lies inside, a recorded bag."""
    bag = bag_folder_of(path)
    if bag is not None:
        raise ParameterError(
            f"{what} '{path}' lies inside the recorded bag '{bag}': its files belong to the "
            "bag; choose a folder outside it"
        )


def run_folder(out_dir: str | Path, name: str, what: str = "--out") -> Path:
    """``out_dir/name`` once checked: inside ``out_dir`` itself (not below, not outside), unused.

    ``name`` must be a plain folder name; a symbolic link of that name pointing elsewhere is
    refused as well. The folder is not created here.
    """
    out = Path(out_dir)
    folder = out / name
    base = out.resolve()
    target = folder.resolve()
    if name in ("", ".", "..") or Path(name).name != name or target.parent != base:
        raise ParameterError(
            f"{what}: the run folder of '{name}' would be '{target}', not a folder directly "
            f"inside '{base}'; a run's name must be a plain folder name"
        )
    if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
        raise ParameterError(f"'{folder}' exists and is not a folder; choose another {what}")
    if folder.is_dir() and any(folder.iterdir()):
        raise ParameterError(
            f"'{folder}' holds a previous run of {name}; choose another {what} or remove it"
        )
    return folder


def check_run_folders(out_dir: str | Path, names: Iterable[str], what: str = "--out") -> None:
    """Every run's folder checked (:func:`run_folder`), and no two runs in the same one."""
    seen: dict[Path, str] = {}
    for name in names:
        folder = run_folder(out_dir, name, what).resolve()
        if folder in seen:
            raise ParameterError(
                f"scenarios '{seen[folder]}' and '{name}' would both write to '{folder}'; "
                "give them different names"
            )
        seen[folder] = name


def check_output_file(path: str | Path, what: str) -> Path:
    """Make sure the file ``path`` can be written at the end, and say why not if it cannot.

    It must name a file (not a folder) in a folder that exists or can be made (it is created).
    A file that already exists is left as it is (opened to append, nothing written); otherwise
    a temporary file is created in the folder and removed: a real write test, as permission
    bits say little to root and nothing of a read-only mount or /proc.
    """
    p = Path(path)
    if p.is_dir():
        raise ParameterError(f"{what} '{p}' is a folder; give a file name, e.g. '{p}/results.xml'")
    if not p.name:
        raise ParameterError(f"{what} '{p}' names no file")
    folder = output_dir(p.parent if str(p.parent) else Path("."), what=f"{what} folder")
    try:
        if p.exists():
            with open(p, "a"):
                pass
        else:
            fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{p.name}.", suffix=".write-test")
            os.close(fd)
            with contextlib.suppress(OSError):
                os.unlink(tmp)
    except OSError as exc:
        raise ParameterError(f"{what} '{p}' cannot be written: {exc.strerror or exc}") from None
    return p
