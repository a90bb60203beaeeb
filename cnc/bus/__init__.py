"""Virtual servo bus: per-period axis increments over python-can to simulated CiA 402 drives.

- ``codec``: the frame set (also in ``cnc.dbc``), struct/numpy encoders and decoders, CRC-8.
- ``load``: worst-case bus load of the cyclic traffic for a bit rate.
- ``drive``: one simulated drive (state machine, setpoint buffer, position loop, fault detection).
- ``servo``: a node of drives on a python-can bus (thread or own process: ``cnc servo-sim``).
- ``controller``: streams a setpoint stream with flow control or real-time pacing (``cnc stream``).
- ``inject``: fault injection on the setpoint frames; ``pacing``: absolute-deadline waits, lateness statistics.
- ``config``: the ``[bus]`` and ``[servo]`` tables of the machine TOML.
"""

from __future__ import annotations

from pathlib import Path

from .codec import Controlword, Fault, FieldOverflow, State
from .config import BusConfig, ServoConfig, bus_config, servo_config
from .controller import Controller, StreamError, StreamResult
from .drive import Drive
from .inject import Injection
from .load import BusLoad, BusLoadError, BusLoadWarning, bus_load, check_bus_load
from .servo import ServoNode

DBC_PATH = Path(__file__).with_name("cnc.dbc")

__all__ = ["DBC_PATH", "BusConfig", "BusLoad", "BusLoadError", "BusLoadWarning", "Controller",
           "Controlword", "Drive", "Fault", "FieldOverflow", "Injection", "ServoConfig", "ServoNode",
           "State", "StreamError", "StreamResult", "bus_config", "bus_load", "check_bus_load",
           "servo_config"]
