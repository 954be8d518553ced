"""A minimal co-simulation driver for the FMU tests (shared by the FMU test modules)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fmpy.simulation import instantiate_fmu

_KEEP_ALIVE: list = []


class Driver:
    """Minimal co-simulation driver of one FMU instance that records log messages."""

    def __init__(self, unzipdir: Path, md) -> None:
        self.messages: list[tuple[int, str]] = []
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.type = {v.name: v.type for v in md.modelVariables}
        self.fmu = instantiate_fmu(str(unzipdir), md, "CoSimulation", logger=self._log)
        # fmpy's native logger proxy keeps ONE global pointer to the latest Python logger for
        # all FMUs (also those using fmpy's default callbacks): freeing it would leave that
        # pointer dangling, so the callbacks live as long as the test process.
        _KEEP_ALIVE.append(self.fmu.callbacks)

    def _log(self, env, name, status, category, message) -> None:
        self.messages.append((status, message.decode()))

    def init(self, start_values: dict | None = None, t0: float = 0.0) -> None:
        self.fmu.setupExperiment(startTime=t0)
        self.fmu.enterInitializationMode()
        for name, value in (start_values or {}).items():
            self.set(name, value)
        self.fmu.exitInitializationMode()

    def set(self, name: str, value) -> None:
        kind = self.type[name]
        if kind == "Real":
            self.fmu.setReal([self.vr[name]], [float(value)])
        elif kind == "Integer":
            self.fmu.setInteger([self.vr[name]], [int(value)])
        else:
            self.fmu.setBoolean([self.vr[name]], [bool(value)])

    def get(self, names: list[str]) -> np.ndarray:
        return np.array(self.fmu.getReal([self.vr[n] for n in names]))

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()

    def rejected_start_values(self, start: dict) -> FMICallException:
        """Set ``start`` during initialisation; exitInitializationMode must fail: the exception."""
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for k, v in start.items():
            self.set(k, v)
        with pytest.raises(FMICallException) as info:
            self.fmu.exitInitializationMode()
        return info.value
