"""Driving an FMU instance through FMPy: instantiate, free, log and error helpers, and the
model-exchange instance that evaluates ``(t, x, u, p) -> (der(x), y)`` for `FMUComponent`.
"""

from __future__ import annotations

import contextlib
import ctypes
from collections.abc import Sequence
from typing import Any

import numpy as np

from .archive import FMUImportError
from .description import FMUSignal, UnpackedFMU

__all__ = ["FMULog", "ModelExchange", "call_error", "free_instance", "instantiate"]


class FMULog:
    """Collects what an FMU logs, for error messages."""

    def __init__(self) -> None:
        self.messages: list[str] = []

    def add(self, status: int, message: bytes | str | None) -> None:
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else \
            str(message or "")
        label = ["ok", "warning", "discard", "error", "fatal", "pending"][status] \
            if 0 <= status < 6 else str(status)
        self.messages.append(f"[{label}] {text}")
        del self.messages[:-20]

    def last(self) -> str:
        errors = [m for m in self.messages if not m.startswith("[ok]")]
        return errors[-1] if errors else ""


def instantiate(fmu: UnpackedFMU, kind: str, instance_name: str,
                log: FMULog) -> Any:
    """An FMPy instance of `fmu` (kind 'me' or 'cs'), instantiated, its log going to `log`."""
    identifier = fmu.require(kind)
    md = fmu.description
    common = {"guid": md.guid, "unzipDirectory": str(fmu.directory),
              "modelIdentifier": identifier, "instanceName": instance_name}
    try:
        if fmu.fmi_version == "2.0":
            from fmpy import fmi2

            cls = fmi2.FMU2Model if kind == "me" else fmi2.FMU2Slave
            instance = cls(**common)
            callbacks = fmi2.fmi2CallbackFunctions()
            callbacks.logger = fmi2.fmi2CallbackLoggerTYPE(
                lambda env, name, status, category, message: log.add(status, message))
            callbacks.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmi2.calloc)
            callbacks.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmi2.free)
            # No fmpy.logging.addLoggerProxy: its proxy is process-wide, and FMPy's default
            # callbacks would go on calling this instance's logger after it is freed. The
            # message arrives unformatted, as the FMU wrote it.
            instance.instantiate(callbacks=callbacks)
        else:
            from fmpy import fmi3

            cls = fmi3.FMU3Model if kind == "me" else fmi3.FMU3Slave
            instance = cls(**common)
            instance.instantiate(
                logMessage=lambda env, status, category, message: log.add(status, message))
    except FMUImportError:
        raise
    except Exception as error:
        detail = log.last()
        raise fmu.error(f"cannot be loaded or instantiated: {error}"
                        + (f" (the FMU says: {detail})" if detail else "")) from None
    return instance


def free_instance(instance: Any) -> None:
    """Terminate and free an FMPy instance (None is ignored). An instance in the error state
    may refuse to terminate; it is freed anyway."""
    if instance is None:
        return
    with contextlib.suppress(Exception):
        instance.terminate()
    with contextlib.suppress(Exception):
        instance.freeInstance()


def call_error(fmu: UnpackedFMU, doing: str, error: Exception, log: FMULog) -> FMUImportError:
    """An error for a failed FMI call, with the FMU's last log message."""
    detail = log.last()
    text = str(error).strip().rstrip(".")
    return fmu.error(f"{doing} failed: {text}" + (f"; the FMU says: {detail}" if detail
                                                   else ""))


class ModelExchange:
    """One model-exchange instance evaluating ``(t, x, u, p) -> (der(x), y)``.

    Parameters are set before initialization; a changed parameter vector resets and
    re-initializes the instance. The last evaluation is cached.
    """

    def __init__(self, fmu: UnpackedFMU, name: str, inputs: Sequence[FMUSignal],
                 outputs: Sequence[FMUSignal], parameters: Sequence[FMUSignal]) -> None:
        self.fmu = fmu
        self.name = name
        self.log = FMULog()
        self.nx = len(fmu.states)
        self.vr_x = [s.value_reference for s in fmu.states]
        self.vr_u = [s.value_reference for s in inputs]
        self.vr_y = [s.value_reference for s in outputs]
        self.vr_p = [s.value_reference for s in parameters]
        self.vr_dx = [s.value_reference for s in fmu.derivatives]
        self.fmi3 = fmu.fmi_version == "3.0"
        self.directional = fmu.provides_directional_derivatives("me")
        self.instance: Any = None
        self.p: np.ndarray | None = None
        self._x = (ctypes.c_double * max(self.nx, 1))()
        self._dx = (ctypes.c_double * max(self.nx, 1))()
        self._key: bytes | None = None
        self._value: np.ndarray | None = None

    def _set(self, vr: list[int], values: Sequence[float]) -> None:
        if not vr:
            return
        if self.fmi3:
            self.instance.setFloat64(vr, [float(v) for v in values])
        else:
            self.instance.setReal(vr, [float(v) for v in values])

    def _get(self, vr: list[int]) -> list[float]:
        if not vr:
            return []
        return list(self.instance.getFloat64(vr) if self.fmi3 else self.instance.getReal(vr))

    def _initialize(self, p: np.ndarray) -> None:
        try:
            if self.instance is None:
                self.instance = instantiate(self.fmu, "me", self.name, self.log)
            else:
                self.instance.reset()
            inst = self.instance
            if self.fmi3:
                self._set(self.vr_p, p)
                inst.enterInitializationMode(startTime=0.0)
                inst.exitInitializationMode()
                while True:
                    needed, *_ = inst.updateDiscreteStates()
                    if not needed:
                        break
            else:
                inst.setupExperiment(startTime=0.0)
                self._set(self.vr_p, p)
                inst.enterInitializationMode()
                inst.exitInitializationMode()
                while True:
                    needed, *_ = inst.newDiscreteStates()
                    if not needed:
                        break
            inst.enterContinuousTimeMode()
        except FMUImportError:
            raise
        except Exception as error:
            self.instance = None
            raise call_error(self.fmu, "initialization", error, self.log) from None
        self.p = np.array(p, dtype=float)
        self._key = None

    def _prepare(self, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> None:
        if self.p is None or not np.array_equal(p, self.p):
            self._initialize(p)
        self.instance.setTime(float(t))
        if self.nx:
            self._x[:] = [float(v) for v in x]
            self.instance.setContinuousStates(self._x, self.nx)
        self._set(self.vr_u, u)

    def _read(self) -> np.ndarray:
        if self.nx:
            if self.fmi3:
                self.instance.getContinuousStateDerivatives(self._dx, self.nx)
            else:
                self.instance.getDerivatives(self._dx, self.nx)
        dx = list(self._dx)[: self.nx]
        return np.array(dx + self._get(self.vr_y), dtype=float)

    def evaluate(self, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``[der(x); y]`` at the given point."""
        key = np.concatenate([[t], x, u, p]).tobytes()
        if key == self._key and self._value is not None:
            return self._value
        try:
            self._prepare(t, x, u, p)
            value = self._read()
        except FMUImportError:
            raise
        except Exception as error:
            self._key = None
            raise call_error(self.fmu, f"evaluation at t = {t:g} s", error, self.log) \
                from None
        self._key, self._value = key, value
        return value

    def directional_derivative(self, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray,
                               seed_x: np.ndarray, seed_u: np.ndarray) -> np.ndarray:
        """``d[der(x); y]/d(x, u) . (seed_x, seed_u)`` from the FMU."""
        unknowns = self.vr_dx + self.vr_y
        knowns = self.vr_x + self.vr_u
        seed = [float(v) for v in np.concatenate([seed_x, seed_u])]
        try:
            self._prepare(t, x, u, p)
            out = self.instance.getDirectionalDerivative(unknowns, knowns, seed)
        except Exception as error:
            self._key = None
            raise call_error(self.fmu, "directional derivative", error, self.log) from None
        return np.array(out, dtype=float)

    def free(self) -> None:
        free_instance(self.instance)
        self.instance = None
