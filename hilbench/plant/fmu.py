"""``plant.kind: fmu``: an FMI 2.0 co-simulation FMU stepped through fmpy (docs/plant.md).

The FMU is checked before anything runs (:func:`check_fmu`): a zip with a
``modelDescription.xml``, FMI 2.0, co-simulation, a binary for this platform, and every
mapped variable present, Real, with a usable causality (inputs: ``input``; outputs:
``output``; start values: ``parameter`` (fixed or tunable) or ``input``; ``parameters``:
settable Real parameters).  Each problem is a ConfigError in one line naming the field.

Between two SBW cycle starts the core calls :meth:`FmuPlant.advance`: the target angle is set
on the mapped input (``fmu = scale * value + offset``) and the FMU takes one ``fmi2DoStep`` of
``plant.dt_s`` per plant step, at communication points t0 + n dt (no accumulated rounding);
the outputs are read once at the end.  A step that does not return fmi2OK, or an output that
is not finite, raises :class:`~hilbench.plant.base.PlantError`: the run ends there, cleanly.
The FMU's own words travel with it: the instance is created with logging on and, where the
model description declares them, only the status categories (``logStatusWarning``,
``logStatusDiscard``, ``logStatusError``, ``logStatusFatal``) enabled; the last few warning,
error and fatal messages it logged are kept (:class:`FmuMessages`) and appended to the error.
"""

from __future__ import annotations

import atexit
import contextlib
import math
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

from hilbench.errors import ConfigError
from hilbench.plant.base import PlantError, Pose
from hilbench.scenario.files import resolve_scenario_file
from hilbench.scenario.model import FmuVariable, PlantConfig, Scenario
from hilbench.vehicle.state import VehicleState
from hilbench.vehicle.stepping import FixedStep, whole_steps

__all__ = ["FMU_EXTRA", "FmuPlant", "check_fmu", "fmu_path"]

FMU_EXTRA = "fmu"
"""The optional-dependency extra that installs fmpy."""

_START_CAUSALITIES = ("parameter", "input")

#: FMI 2.0's recommended log categories for non-OK statuses (FMI 2.0.4 section 2.2.4).
_STATUS_CATEGORIES = ("logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal")
_FMI2_WARNING = 1  # fmi2Status: OK 0, Warning 1, Discard 2, Error 3, Fatal 4, Pending 5
_KEEP_MESSAGES = 3
_MESSAGE_CHARS = 240


class FmuMessages:
    """The FMU's logger callback: keeps its last few messages of status warning or worse.

    Messages are decoded leniently, made one line and cut to a bounded length, so whatever an
    FMU logs (binary junk, megabytes, a message per step) costs bounded memory and cannot
    break the one-line error that quotes them.
    """

    def __init__(self) -> None:
        from collections import deque

        self._kept: deque[str] = deque(maxlen=_KEEP_MESSAGES)
        self.callbacks: Any = None

    def install(self) -> Any:
        """fmpy callback functions whose logger is :meth:`log` (variadic args formatted by
        fmpy's native proxy); kept on ``self`` so ctypes does not free them under the FMU."""
        from ctypes import byref

        from fmpy import fmi2
        from fmpy.logging import addLoggerProxy

        cb = fmi2.fmi2CallbackFunctions()
        cb.logger = fmi2.fmi2CallbackLoggerTYPE(self.log)
        cb.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmi2.calloc)
        cb.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmi2.free)
        addLoggerProxy(byref(cb))
        self.callbacks = cb
        return cb

    def log(self, _env: Any, _name: Any, status: int, _category: Any, message: Any) -> None:
        try:
            if status < _FMI2_WARNING:
                return
            raw = message if isinstance(message, bytes) else str(message).encode()
            text = " ".join(raw[: 4 * _MESSAGE_CHARS].decode("utf-8", "replace").split())
            if len(text) > _MESSAGE_CHARS:
                text = text[: _MESSAGE_CHARS - 3] + "..."
            if text:
                self._kept.append(text)
        except Exception:  # a logger callback must never raise into the FMU's C code
            return

    def take(self) -> str:
        """The kept messages as one clause (``'; the FMU said: "..." | "..."'``), then
        forgotten; empty when it said nothing."""
        if not self._kept:
            return ""
        said = " | ".join(f'"{m}"' for m in self._kept)
        self._kept.clear()
        return f"; the FMU said: {said}"


def _fmpy() -> Any:
    try:
        import fmpy
    except ImportError:
        raise ConfigError(
            f"plant.kind: kind 'fmu' needs fmpy, expected it installed "
            f"(pip install 'hilbench[{FMU_EXTRA}]'), got no module named fmpy"
        ) from None
    return fmpy


def fmu_path(scn: Scenario, base_dir: Path | None) -> Path:
    """``plant.fmu_file`` resolved and confined like ``delay.trace_file``."""
    base = base_dir if base_dir is not None else Path.cwd()
    return resolve_scenario_file(scn.plant.fmu_file, "plant.fmu_file", base / "<scenario>")


def one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def _said_by(exc: BaseException) -> str:
    """fmpy's one-line error without its full stop (the FMU's own words may follow)."""
    return one_line(exc).rstrip(".")


def _bad(path: Path, expected: str) -> ConfigError:
    return ConfigError(f"plant.fmu_file: {path}: expected {expected}")


#: The largest modelDescription.xml read, bytes (checked declared and as inflated: a small zip
#: can inflate to gigabytes; a large real FMU's description is a few MB).
MAX_DESCRIPTION_BYTES = 32 << 20
#: The largest FMU unpacked, bytes in all (declared sizes), and the most entries.
MAX_UNPACKED_BYTES = 1 << 30
MAX_ENTRIES = 10_000


def _check_entries(path: Path, infos: list[zipfile.ZipInfo]) -> None:
    """Refuse entry names that fmpy refuses or that would leave the unpack directory (a
    backslash, a drive letter, a leading slash, a ``..`` component, NUL), too many entries, and
    declared sizes beyond the caps, before anything is extracted."""
    if len(infos) > MAX_ENTRIES:
        raise _bad(path, f"a zip of at most {MAX_ENTRIES} entries, got {len(infos)}")
    total = 0
    for info in infos:
        name = info.filename
        parts = name.split("/")
        if "\\" in name or ":" in name or name.startswith("/") or "\x00" in name or ".." in parts:
            raise _bad(
                path,
                f"zip entry names that are relative paths with forward slashes and no '..', "
                f"drive letter or leading slash, got {name[:80]!r}",
            )
        total += info.file_size
    if total > MAX_UNPACKED_BYTES:
        raise _bad(
            path, f"at most {MAX_UNPACKED_BYTES} bytes unpacked, got {total} declared by the zip"
        )


def _read_bounded(path: Path, zf: zipfile.ZipFile, name: str, cap: int) -> bytes:
    """The entry's bytes, refused beyond ``cap`` as declared or as actually inflated."""
    info = zf.getinfo(name)
    if info.file_size > cap:
        raise _bad(path, f"{name} of at most {cap} bytes, got {info.file_size} declared")
    with zf.open(info) as fh:
        data = fh.read(cap + 1)
    if len(data) > cap:
        raise _bad(path, f"{name} of at most {cap} bytes, got more when inflated")
    return data


def check_fmu(path: Path, cfg: PlantConfig) -> Any:
    """Check the FMU at ``path`` against the variable maps of ``cfg``; its model description.

    ConfigError (one line) for anything that would stop it from running as the plant.
    """
    if not zipfile.is_zipfile(path):
        raise _bad(path, "an FMU (a zip archive), got a file that is not a zip")
    try:
        with zipfile.ZipFile(path) as zf:
            _check_entries(path, zf.infolist())
            xml = _read_bounded(path, zf, "modelDescription.xml", MAX_DESCRIPTION_BYTES)
    except KeyError:
        raise _bad(path, "a zip with modelDescription.xml at its root, got none") from None
    except (zipfile.BadZipFile, OSError, EOFError, RuntimeError, ValueError) as exc:
        # RuntimeError: an encrypted entry; ValueError, EOFError: a corrupt stream
        raise _bad(path, f"a readable zip archive, got {type(exc).__name__}: {exc}") from None
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise _bad(path, f"modelDescription.xml to be XML, got {exc}") from None
    version = root.get("fmiVersion", "")
    if version != "2.0":
        raise _bad(path, f"FMI 2.0, got FMI {version or '(no fmiVersion)'}")
    if root.find("CoSimulation") is None:
        kinds = "model exchange only" if root.find("ModelExchange") is not None else "neither"
        raise _bad(path, f"an FMU with co-simulation, got {kinds}")
    fmpy = _fmpy()
    try:
        md = fmpy.read_model_description(str(path), validate=True)
    except Exception as exc:  # fmpy's validator raises plain exceptions with its findings
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise _bad(path, f"a valid modelDescription.xml, got: {first}") from None
    platforms = fmpy.supported_platforms(str(path))
    if fmpy.platform not in platforms:
        have = ", ".join(platforms) or "none"
        raise _bad(path, f"a binary for platform {fmpy.platform}, got {have}")
    by_name = {v.name: v for v in md.modelVariables}
    groups: list[tuple[str, dict[str, FmuVariable], tuple[str, ...]]] = [
        ("inputs", {str(k): v for k, v in cfg.inputs.items()}, ("input",)),
        ("outputs", {str(k): v for k, v in cfg.outputs.items()}, ("output",)),
        ("start", {str(k): v for k, v in cfg.start.items()}, _START_CAUSALITIES),
    ]
    for group, mapping, causalities in groups:
        for quantity, var in mapping.items():
            field = f"plant.{group}.{quantity}"
            v = by_name.get(var.name)
            if v is None:
                raise ConfigError(
                    f"{field}: expected a variable of {path}, got {var.name!r} (no such variable)"
                )
            if v.type != "Real":
                raise ConfigError(f"{field}: expected a Real variable, got {var.name!r} ({v.type})")
            if v.causality not in causalities:
                want = " or ".join(causalities)
                raise ConfigError(
                    f"{field}: expected a variable with causality {want}, got {var.name!r} "
                    f"with causality {v.causality}"
                )
            if group == "start" and v.variability == "constant":
                raise ConfigError(
                    f"{field}: expected a settable variable, got {var.name!r} (variability "
                    "constant)"
                )
    for name in cfg.parameters:
        field = f"plant.parameters.{name}"
        v = by_name.get(name)
        if v is None:
            raise ConfigError(
                f"{field}: expected a variable of {path}, got {name!r} (no such variable)"
            )
        if v.type != "Real" or v.causality != "parameter" or v.variability == "constant":
            raise ConfigError(
                f"{field}: expected a settable Real parameter, got {name!r} ({v.type}, "
                f"causality {v.causality}, variability {v.variability})"
            )
    return md


_UNPACKED: dict[tuple[str, int, int], Path] = {}


def _unpacked(fmpy: Any, path: Path) -> Path:
    """The FMU unpacked once per process (by path, size and mtime), removed at exit.

    Instances of one FMU share the unpacked files and so the loaded shared library, which is
    never unloaded: a run frees its instance (``fmi2FreeInstance``) only.  A sweep of many
    runs of one FMU in one process loads it once, and an FMU whose library keeps state past
    its instances (pythonfmu's embed a Python interpreter) is never unloaded under it.
    """
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    d = _UNPACKED.get(key)
    if d is None or not d.is_dir():
        d = Path(tempfile.mkdtemp(prefix="hilbench-fmu-"))  # ours: removed on any failure
        try:
            fmpy.extract(str(path), unzipdir=str(d))
        except BaseException as exc:
            shutil.rmtree(d, ignore_errors=True)
            if isinstance(exc, Exception):
                raise _bad(path, f"a zip that unpacks, got: {one_line(exc)}") from None
            raise
        _UNPACKED[key] = d
        atexit.register(shutil.rmtree, d, ignore_errors=True)
    return d


class FmuPlant(FixedStep):
    """An FMI 2.0 co-simulation FMU as the plant (see the module docstring)."""

    def __init__(self, path: Path, cfg: PlantConfig, *, pose: Pose) -> None:
        md = check_fmu(path, cfg)
        fmpy = _fmpy()
        from fmpy.fmi2 import FMU2Slave

        self.path = path
        self.dt = cfg.dt_s
        self._t0 = 0.0
        self._steps = 0
        vr = {v.name: v.valueReference for v in md.modelVariables}
        inp = cfg.inputs["steer_angle"]
        self._in_vr = [vr[inp.name]]
        self._in_map = (inp.scale, inp.offset)
        self._outs = list(cfg.outputs.items())
        self._out_vrs = [vr[v.name] for _, v in self._outs]
        self._target = 0.0
        self._closed = False
        self._dir = _unpacked(fmpy, path)
        self._fmu: Any = None
        self._messages = FmuMessages()
        try:
            fmu = FMU2Slave(
                guid=md.guid,
                unzipDirectory=str(self._dir),
                modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="hilbench-plant",
            )
            fmu.instantiate(loggingOn=True, callbacks=self._messages.install())
            self._fmu = fmu
            declared = {c.name for c in getattr(md, "logCategories", [])}
            wanted = [c for c in _STATUS_CATEGORIES if c in declared]
            if wanted:  # only the status messages: a chatty FMU's debug log stays off
                fmu.setDebugLogging(True, wanted)
            fmu.setupExperiment(startTime=self._t0)
            fmu.enterInitializationMode()
            for name, value in cfg.parameters.items():
                fmu.setReal([vr[name]], [value])
            start = {"x": pose.x, "y": pose.y, "psi": pose.psi, "vx": pose.vx}
            for quantity, var in cfg.start.items():
                fmu.setReal([vr[var.name]], [var.scale * start[quantity] + var.offset])
            fmu.exitInitializationMode()
            self._state = self._read()
        except Exception as exc:  # anything the FMU's own code or fmpy's call layer raises
            self.close()
            if isinstance(exc, ConfigError):
                raise
            said = self._messages.take()
            raise _bad(
                path,
                f"an FMU that instantiates and initialises, got: {_said_by(exc)}{said}",
            ) from None

    def advance(self, target_delta: float, duration: float) -> VehicleState:
        steps = whole_steps(duration, self.dt, "FmuPlant")
        if not math.isfinite(target_delta):
            raise ConfigError(f"FmuPlant.advance: target must be finite, got {target_delta}")
        if self._closed:
            raise PlantError(f"plant: FMU {self.path.name} is closed")
        self._target = target_delta
        scale, offset = self._in_map
        value = [scale * target_delta + offset]
        fmu = self._fmu
        for _ in range(steps):
            t = self.t
            try:
                fmu.setReal(self._in_vr, value)
                fmu.doStep(currentCommunicationPoint=t, communicationStepSize=self.dt)
            except Exception as exc:  # fmpy raises FMICallException for a status != fmi2OK
                raise PlantError(
                    f"plant: FMU {self.path.name} failed at t={t:.6f} s: {_said_by(exc)}"
                    f"{self._messages.take()}"
                ) from None
            self._steps += 1
        self._state = self._read()
        return self._state

    def _read(self) -> VehicleState:
        t = self.t
        try:
            raw = self._fmu.getReal(self._out_vrs)
        except Exception as exc:
            raise PlantError(
                f"plant: FMU {self.path.name} failed at t={t:.6f} s: {_said_by(exc)}"
                f"{self._messages.take()}"
            ) from None
        got: dict[str, float] = {}
        for (quantity, var), value in zip(self._outs, raw, strict=True):
            v = (float(value) - var.offset) / var.scale
            if not math.isfinite(v):
                raise PlantError(
                    f"plant: FMU {self.path.name} output {var.name} ({quantity}) is {value} "
                    f"at t={t:.6f} s"
                )
            got[quantity] = v
        vx, r = got["vx"], got["yaw_rate"]
        return VehicleState(
            t=t,
            x=got["x"],
            y=got["y"],
            psi=got["psi"],
            vx=vx,
            vy=got["vy"],
            r=r,
            delta=got.get("steer_angle", self._target),
            delta_rate=got.get("steer_rate", 0.0),
            ay=got.get("ay", vx * r),
            alpha_f=got.get("alpha_f", 0.0),
            alpha_r=got.get("alpha_r", 0.0),
        )

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        fmu, self._fmu = self._fmu, None
        if fmu is not None:
            # an FMU that failed may refuse to terminate; free it all the same
            with contextlib.suppress(Exception):
                fmu.terminate()
            with contextlib.suppress(Exception):
                fmu.fmi2FreeInstance(fmu.component)
        # the shared library stays loaded for the next instance (see _unpacked)
