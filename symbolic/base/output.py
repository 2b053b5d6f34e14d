"""Writing files safely: checked paths, no symlinks followed, nothing overwritten that lmict did not write.

Every command that writes validates its output paths *before* the work (:func:`check_output_file`,
:class:`OutputDir`).  A folder lmict writes into keeps a manifest (``.lmict-manifest.json``: file name
-> sha256 of what lmict wrote); a file is overwritten only when the manifest says lmict wrote it and it
is unchanged since, or with ``force``.  A single output file (``--json``) may be overwritten when it
is an lmict JSON file (its ``format`` starts with ``lmict-``) or with ``force``.  Symbolic links are
never written through, and nothing is written under /proc, /sys or /dev.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
from pathlib import Path

from ..errors import OutputPathError

MANIFEST = ".lmict-manifest.json"
_FORBIDDEN = ("/proc", "/sys", "/dev")


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _forbidden(p: Path) -> bool:
    s = str(p.absolute())
    return any(s == f or s.startswith(f + "/") for f in _FORBIDDEN)


def _is_lmict_json(p: Path) -> bool:
    try:
        if p.stat().st_size > 50_000_000:
            return False
        d = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        return False
    return isinstance(d, dict) and isinstance(d.get("format"), str) and d["format"].startswith("lmict-")


def check_output_file(path: str | Path, *, force: bool = False, what: str = "output file") -> Path:
    """Validate a path lmict will write one file to (before any work is done); returns it.

    Parameters
    ----------
    path : str or Path
        The file to be written.
    force : bool
        Allow overwriting an existing regular file that lmict did not write.
    what : str
        What the file is (``"--json file"``), the head of every message.

    Returns
    -------
    Path
        ``Path(path)``, unchanged, once every check passed (nothing is created).

    Raises
    ------
    OutputPathError
        A directory, a link, a device, a path under /proc, /sys or /dev, an unwritable or missing
        folder, or an existing file lmict did not write (without ``force``).
    """
    p = Path(path)
    if str(path) == "" or _forbidden(p):
        raise OutputPathError(f"{what} {str(path)!r}: lmict does not write here; choose a file in your project")
    if p.is_symlink():
        raise OutputPathError(f"{what} {p} is a symbolic link; lmict never writes through links")
    if p.exists():
        if p.is_dir():
            raise OutputPathError(f"{what} {p} is a folder; give a file name")
        if not stat.S_ISREG(p.stat().st_mode):
            raise OutputPathError(f"{what} {p} is not a regular file")
        if not force and not _is_lmict_json(p):
            raise OutputPathError(f"{what} {p} exists and was not written by lmict; remove it or pass --force")
    parent = p.parent if str(p.parent) else Path(".")
    if parent.is_symlink():
        raise OutputPathError(f"the folder of {what} {p} is a symbolic link; lmict never writes through links")
    if not parent.is_dir():
        raise OutputPathError(f"the folder {parent} of {what} {p} does not exist (or is not a folder)")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"the folder {parent} of {what} {p} is not writable")
    return p


def write_file(path: str | Path, data: str | bytes, *, force: bool = False, what: str = "output file") -> Path:
    """Write one file after :func:`check_output_file` (atomically: a temporary file, then a rename).

    Parameters
    ----------
    path : str or Path
        The file to write.
    data : str or bytes
        Its content; a str is written as UTF-8.
    force : bool
        As in :func:`check_output_file`.
    what : str
        What the file is, for the messages.

    Returns
    -------
    Path
        The path written.

    Raises
    ------
    OutputPathError
        From :func:`check_output_file`, before anything is written.
    """
    p = check_output_file(path, force=force, what=what)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    tmp = p.with_name(f".{p.name}.lmict-tmp")
    with open(tmp, "wb") as fh:
        fh.write(raw)
    os.replace(tmp, p)
    return p


class OutputDir:
    """A folder lmict writes several files into (generated C, figures, a report).

    The folder is created when missing (its parent must exist); ``check(name)`` gives the path of one
    file after checking it may be written; ``write(name, data)`` writes it and records it in the
    manifest.
    """

    def __init__(self, path: str | Path, *, force: bool = False, what: str = "output folder") -> None:
        self.root = Path(path)
        self.force = force
        self.what = what
        if str(path) == "" or _forbidden(self.root):
            raise OutputPathError(f"{what} {str(path)!r}: lmict does not write here; choose a folder in your project")
        if self.root.is_symlink():
            raise OutputPathError(f"{what} {self.root} is a symbolic link; lmict never writes through links")
        if self.root.exists() and not self.root.is_dir():
            raise OutputPathError(f"{what} {self.root} exists and is not a folder")
        parent = self.root.absolute().parent
        if not self.root.exists():
            if not parent.is_dir():
                raise OutputPathError(f"{what} {self.root}: its parent folder {parent} does not exist")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise OutputPathError(f"{what} {self.root}: its parent folder {parent} is not writable")
            self.root.mkdir()
        elif not os.access(self.root, os.W_OK | os.X_OK):
            raise OutputPathError(f"{what} {self.root} is not writable")
        self._manifest: dict[str, str] | None = None

    def _load(self) -> dict[str, str]:
        if self._manifest is None:
            m = self.root / MANIFEST
            d: dict = {}
            if m.is_file() and not m.is_symlink():
                try:
                    d = json.loads(m.read_text(encoding="utf-8"))
                except (OSError, UnicodeDecodeError, ValueError, RecursionError):
                    d = {}
            self._manifest = {k: v for k, v in d.items() if isinstance(k, str) and isinstance(v, str)} if isinstance(
                d, dict) else {}
        return self._manifest

    def check(self, name: str) -> Path:
        """The path of ``name`` in the folder, if lmict may write it (see the module docstring).

        Parameters
        ----------
        name : str
            A bare file name (no folder part).

        Returns
        -------
        Path
            ``root / name``; nothing is written.

        Raises
        ------
        OutputPathError
            When ``name`` is empty, has a folder part, is ``.``, ``..`` or the manifest; when the path is a symbolic
            link or exists and is not a regular file; or (without ``force``) when it exists and the manifest has no
            sha256 for it or a different one (lmict did not write it, or it was changed since).
        """
        if not name or Path(name).name != name or name in (".", "..", MANIFEST):
            raise OutputPathError(f"refusing to write {name!r} outside {self.root}")
        p = self.root / name
        if p.is_symlink():
            raise OutputPathError(f"{p} is a symbolic link; lmict never writes through links")
        if p.exists():
            if not p.is_file():
                raise OutputPathError(f"{p} exists and is not a regular file")
            if not self.force:
                known = self._load().get(name)
                if known is None or known != _sha(p.read_bytes()):
                    raise OutputPathError(f"{p} exists and was not written by lmict (or was changed since); remove "
                                          "it or pass --force")
        return p

    def check_all(self, names: list[str]) -> None:
        """Check every file that will be written, before the work.

        Parameters
        ----------
        names : list of str
            The bare file names the command will write.

        Raises
        ------
        OutputPathError
            From :meth:`check`, for the first name that may not be written.
        """
        for n in names:
            self.check(n)

    def write(self, name: str, data: str | bytes) -> Path:
        """Write ``name`` atomically (a temporary file, then a rename) and record its sha256 in the manifest.

        Parameters
        ----------
        name : str
            A bare file name, checked by :meth:`check` first.
        data : str or bytes
            Its content; a str is written as UTF-8.

        Returns
        -------
        Path
            The path written.

        Raises
        ------
        OutputPathError
            From :meth:`check`, or when the manifest itself is a symbolic link.
        """
        p = self.check(name)
        raw = data.encode("utf-8") if isinstance(data, str) else data
        tmp = self.root / f".{name}.lmict-tmp"
        with open(tmp, "wb") as fh:
            fh.write(raw)
        os.replace(tmp, p)
        man = self._load()
        man[name] = _sha(raw)
        self._save()
        return p

    def _save(self) -> None:
        m = self.root / MANIFEST
        if m.is_symlink():
            raise OutputPathError(f"{m} is a symbolic link; lmict never writes through links")
        tmp = self.root / f".{MANIFEST}.lmict-tmp"
        tmp.write_text(json.dumps(dict(sorted((self._manifest or {}).items())), indent=1) + "\n")
        os.replace(tmp, m)
