"""Output directories that always hold one run (docs/faults.md, "Run directories").

Every command that writes a directory (sim, run, replay, compare, sweep, tune) writes it into a
fresh temporary sibling (``.NAME.tmp-XXXX`` beside the target) and renames it into place at
the end, so the target never mixes the files of two runs:

* a target that does not exist, or is an empty directory, is simply taken;
* a target that holds files is refused (one line) unless ``--force`` is given, and ``--force``
  replaces only a directory that holds hilbench output (one of :data:`MARKERS`): the old
  directory is moved aside, the new one renamed in, the old one deleted;
* a target that is a file, a symbolic link, the working directory or one of its parents,
  or whose parent cannot be created or written, is refused before any work;
* when the command fails, the staged directory is put in place only if it already holds the
  run's own record (``keep``: metrics.json of a partial bench run says ``"complete": false``
  and why); otherwise it is deleted, and the target is left as it was.

``hilbench run`` writes in place instead (``in_place``): ``hilbench watch`` and ``tail -f``
follow its ``bus.log`` while it runs, so the directory is made fresh at the target first (an
earlier run is moved aside and deleted, with ``--force``), and deleted again if the run fails
before it wrote its partial metrics.json.

Default directory names come from the scenario's ``name``, which is free text: :func:`run_name`
makes it one harmless path component.  Light at import time (standard library only).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import unicodedata
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from hilbench.errors import InputError

__all__ = ["MARKERS", "default_out", "run_name", "staged"]

#: Files that mark a directory as hilbench output (what ``--force`` may replace).
MARKERS = (
    "metrics.json",
    "scenario.yaml",
    "bus.log",
    "trace.csv",
    "results.json",
    "tune.json",
    "checkpoint.json",
    "tuned.yaml",
)
_MAX_NAME = 100
_KEEP_CHARS = "._+-"


def run_name(name: str) -> str:
    """``name`` as one path component: letters, digits and ``._+-`` kept, anything else
    (slashes, NUL and other control characters, bidirectional overrides, spaces) replaced
    by ``_``; no leading dot or dash (no ``..``, no hidden directory, no option-like name);
    at most 100 characters; never empty."""
    text = unicodedata.normalize("NFKC", name)
    out: list[str] = []
    for ch in text:
        cat = unicodedata.category(ch)
        ok = cat[0] in "LN" or ch in _KEEP_CHARS
        out.append(ch if ok else "_")
    s = "".join(out)
    while "__" in s:
        s = s.replace("__", "_")
    s = s.lstrip(".-_")[:_MAX_NAME].rstrip("._")
    return s or "run"


def default_out(base: Path, *, force: bool = False) -> Path:
    """The directory a command writes when no ``--out`` is given: ``base`` while it is free
    (missing or empty), else the first free ``base-2``, ``base-3``, ...; so running the same
    command twice keeps both runs instead of refusing the second (an explicit ``--out`` that
    holds a run is still refused without ``--force``).  With ``force``: ``base`` itself."""
    if force:
        return base
    for n in range(1, 10_000):
        cand = base if n == 1 else base.with_name(f"{base.name}-{n}")
        try:
            if not cand.exists() or (cand.is_dir() and not any(cand.iterdir())):
                return cand
        except OSError:
            return cand  # let the staging refuse it with its reason
    raise InputError(f"{base}: 10000 earlier runs beside it; give --out")


def _refuse(final: Path, why: str) -> InputError:
    return InputError(f"--out {final}: {why}")


def _holds(final: Path) -> list[str]:
    try:
        return sorted(p.name for p in final.iterdir())
    except OSError as exc:
        raise _refuse(final, f"cannot read it: {exc.strerror}") from None


def _check_target(final: Path, force: bool) -> bool:
    """Refuse a target that cannot take the run; True when it exists (to be replaced)."""
    if final.is_symlink():
        raise _refuse(final, "expected a directory, got a symbolic link")
    if final.exists() and not final.is_dir():
        raise _refuse(final, "expected a directory, got an existing file")
    here = Path.cwd().resolve()
    resolved = final.resolve()
    if resolved == here or resolved in here.parents:
        raise _refuse(final, "expected a directory other than the working directory or its parents")
    if not final.exists():
        return False
    names = _holds(final)
    if not names:
        return True
    shown = ", ".join(names[:4]) + (", ..." if len(names) > 4 else "")
    if not force:
        raise _refuse(
            final, f"holds another run ({shown}); give --force to replace it, or another --out"
        )
    if not any(n in MARKERS for n in names):
        raise _refuse(
            final, f"holds files that are not hilbench output ({shown}); choose another --out"
        )
    return True


def _make_sibling(final: Path) -> Path:
    parent = final.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _refuse(final, f"cannot create {parent}: {exc.strerror}") from None
    if not parent.is_dir():
        raise _refuse(final, f"{parent} is not a directory")
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.tmp-", dir=parent))
    except OSError as exc:
        raise _refuse(final, f"cannot write in {parent}: {exc.strerror}") from None
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o777 & ~umask)
    return tmp


def _fresh_in_place(final: Path, replace: bool, keep: tuple[str, ...]) -> Iterator[Path]:
    tmp = _make_sibling(final)  # checks that the parent can be written
    if replace and final.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{final.name}.old-", dir=final.parent))
        os.rename(final, old / "run")
        shutil.rmtree(old, ignore_errors=True)
    os.rename(tmp, final)
    try:
        yield final
    except BaseException:
        if not any((final / k).exists() for k in keep):
            shutil.rmtree(final, ignore_errors=True)
        raise


def _place(tmp: Path, final: Path, replace: bool) -> None:
    if replace and final.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{final.name}.old-", dir=final.parent))
        os.rename(final, old / "run")
        os.rename(tmp, final)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.rename(tmp, final)


@contextmanager
def staged(
    final: Path,
    *,
    force: bool = False,
    keep: tuple[str, ...] = ("metrics.json",),
    in_place: bool = False,
) -> Iterator[Path]:
    """Check ``final``, yield a fresh temporary sibling to write the run into, and rename it
    to ``final`` when the block ends (see the module docstring for failures).

    ``in_place`` (``hilbench run``, whose log ``hilbench watch`` follows while it is written):
    the run is written into ``final`` itself, made fresh -- an empty directory, or the old
    run moved aside and deleted first (``--force``) -- so it still never mixes two runs; on
    a failure without ``keep`` files it is deleted.
    """
    replace = _check_target(final, force)
    if in_place:
        yield from _fresh_in_place(final, replace, keep)
        return
    tmp = _make_sibling(final)
    try:
        yield tmp
    except BaseException:
        if any((tmp / k).exists() for k in keep):
            _place(tmp, final, replace)
        else:
            shutil.rmtree(tmp, ignore_errors=True)
        raise
    _place(tmp, final, replace)
