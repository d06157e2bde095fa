"""Run configuration: one TOML file describes one run completely.

Sections (all optional but ``[run]``; defaults in brackets):

    [run]         controller = "smc"|"gs", arithmetic = "float"|"fixed" ["float"],
                  backend = "ctypes"|"reference" ["ctypes"], duration_s [120],
                  name [file stem]
    [vehicle]     file = path or "reference" ["reference"]
    [tuning]      file = path or "default" ["default"]; any key of the
                  tuning file's sections as overrides, e.g. smc.rho = 0.2
    [plant]       substeps [10], gravity ["linear"], servo_limit_deg [6],
                  servo_rate_limit_deg_s [25], servo_tau_s [0.1]
    [wind]        type = "calm"|"gust"|"table" ["calm"]; gust: amplitude_mps,
                  onset_s, duration_s; table: file
    [uncertainty] coefficient = factor, e.g. Z_theta = 1.5 (plant only)
    [sensors]     seed, q_bias, q_noise, theta_bias, theta_noise,
                  v_z_bias, v_z_noise
    [can]         settings of the CAN backend (interface, mode, faults...),
                  kept as given here and validated by :mod:`harness.canbus`

Relative paths are taken from the config file's folder. Unknown keys, wrong
types and bad values raise :class:`pysim.ConfigError` naming the file and key.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pysim.errors import ConfigError
from pysim.plant import PlantConfig
from pysim.sensors import ChannelError, SensorConfig
from pysim.vehicle import COEFFICIENTS

CONTROLLERS = ("smc", "gs")
ARITHMETICS = ("float", "fixed")


@dataclass(frozen=True)
class WindConfig:
    type: str = "calm"
    amplitude_mps: float = 0.0
    onset_s: float = 0.0
    duration_s: float = 1.0
    file: str | None = None


@dataclass(frozen=True)
class RunConfig:
    """Everything that defines one closed-loop run."""

    name: str
    controller: str
    arithmetic: str = "float"
    backend: str = "ctypes"
    duration_s: float = 120.0
    vehicle_file: str | None = None
    tuning_file: str | None = None
    tuning_overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    substeps: int = 10
    plant: PlantConfig = PlantConfig()
    wind: WindConfig = WindConfig()
    uncertainty: dict[str, float] = field(default_factory=dict)
    sensors: SensorConfig = SensorConfig()
    can: dict[str, Any] = field(default_factory=dict)

    def with_(self, **changes: Any) -> RunConfig:
        from dataclasses import replace

        return replace(self, **changes)


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file; errors name the file."""
    p = Path(path)
    try:
        with p.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{p}: file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read: {exc}") from None


def _num(where: str, v: Any, *, positive: bool = False, integer: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(f"{where}: {v!r} is not a number")
    if integer and not isinstance(v, int):
        raise ConfigError(f"{where}: {v!r} must be an integer")
    if not math.isfinite(v):
        raise ConfigError(f"{where}: {v!r} is not finite")
    if positive and v <= 0:
        raise ConfigError(f"{where}: {v!r} must be > 0")
    return v


def _str(where: str, v: Any, choices: tuple[str, ...] | None = None) -> str:
    if not isinstance(v, str):
        raise ConfigError(f"{where}: {v!r} is not a string")
    if choices and v not in choices:
        raise ConfigError(f"{where}: {v!r} is not one of {', '.join(choices)}")
    return v


def _section(src: str, data: dict[str, Any], name: str, allowed: set[str]) -> dict[str, Any]:
    sec = data.get(name, {})
    if not isinstance(sec, dict):
        raise ConfigError(f"{src}: [{name}] must be a table")
    unknown = set(sec) - allowed
    if unknown:
        raise ConfigError(
            f"{src}: [{name}] unknown key(s) {', '.join(sorted(unknown))} "
            f"(allowed: {', '.join(sorted(allowed))})"
        )
    return sec


def _path(base: Path | None, v: str) -> str:
    p = Path(v)
    if base is not None and not p.is_absolute():
        p = base / p
    return str(p)


def parse_run_config(data: dict[str, Any], src: str = "<config>",
                     base: Path | None = None) -> RunConfig:
    """Build a :class:`RunConfig` from parsed TOML data (strict)."""
    top_allowed = {"run", "vehicle", "tuning", "plant", "wind", "uncertainty", "sensors", "can"}
    unknown = set(data) - top_allowed
    if unknown:
        raise ConfigError(f"{src}: unknown section(s) {', '.join(sorted(unknown))}")
    run = _section(src, data, "run", {"controller", "arithmetic", "backend", "duration_s", "name"})
    if "controller" not in run:
        raise ConfigError(f"{src}: [run] controller is required (smc or gs)")
    controller = _str(f"{src}: run.controller", run["controller"], CONTROLLERS)
    arithmetic = _str(f"{src}: run.arithmetic", run.get("arithmetic", "float"), ARITHMETICS)
    backend = _str(f"{src}: run.backend", run.get("backend", "ctypes"),
                   ("ctypes", "reference", "can"))
    duration = _num(f"{src}: run.duration_s", run.get("duration_s", 120.0), positive=True)
    name = _str(f"{src}: run.name", run.get("name", Path(src).stem))

    veh = _section(src, data, "vehicle", {"file"})
    vfile = veh.get("file", "reference")
    vfile = None if vfile == "reference" else _path(base, _str(f"{src}: vehicle.file", vfile))

    tun = data.get("tuning", {})
    if not isinstance(tun, dict):
        raise ConfigError(f"{src}: [tuning] must be a table")
    tfile = tun.get("file", "default")
    tfile = None if tfile == "default" else _path(base, _str(f"{src}: tuning.file", tfile))
    overrides = {k: v for k, v in tun.items() if k != "file"}
    for k, v in overrides.items():
        if not isinstance(v, dict):
            raise ConfigError(f"{src}: tuning.{k} must be a table of overrides (e.g. tuning.smc.rho)")

    pl = _section(src, data, "plant", {"substeps", "gravity", "servo_limit_deg",
                                        "servo_rate_limit_deg_s", "servo_tau_s"})
    substeps = int(_num(f"{src}: plant.substeps", pl.get("substeps", 10), positive=True, integer=True))
    pcfg = PlantConfig(
        servo_tau_s=_num(f"{src}: plant.servo_tau_s", pl.get("servo_tau_s", 0.1), positive=True),
        servo_rate_limit_deg_s=_num(f"{src}: plant.servo_rate_limit_deg_s",
                                    pl.get("servo_rate_limit_deg_s", 25.0), positive=True),
        servo_limit_deg=_num(f"{src}: plant.servo_limit_deg", pl.get("servo_limit_deg", 6.0),
                             positive=True),
        gravity=_str(f"{src}: plant.gravity", pl.get("gravity", "linear"), ("linear", "nonlinear")),
    )
    if substeps < pcfg.min_substeps:
        raise ConfigError(f"{src}: plant.substeps {substeps}: at least {pcfg.min_substeps} "
                          "plant steps per control period")

    wd = _section(src, data, "wind", {"type", "amplitude_mps", "onset_s", "duration_s", "file"})
    wtype = _str(f"{src}: wind.type", wd.get("type", "calm"), ("calm", "gust", "table"))
    if wtype == "gust":
        for k in ("amplitude_mps", "onset_s", "duration_s"):
            if k not in wd:
                raise ConfigError(f"{src}: wind.{k} is required for a gust")
        wind = WindConfig("gust", _num(f"{src}: wind.amplitude_mps", wd["amplitude_mps"]),
                          _num(f"{src}: wind.onset_s", wd["onset_s"]),
                          _num(f"{src}: wind.duration_s", wd["duration_s"], positive=True))
    elif wtype == "table":
        if "file" not in wd:
            raise ConfigError(f"{src}: wind.file is required for a wind table")
        wind = WindConfig("table", file=_path(base, _str(f"{src}: wind.file", wd["file"])))
    else:
        wind = WindConfig()

    unc = _section(src, data, "uncertainty", set(COEFFICIENTS))
    uncertainty = {k: _num(f"{src}: uncertainty.{k}", v) for k, v in unc.items()}

    se = _section(src, data, "sensors", {"seed", "q_bias", "q_noise", "theta_bias",
                                          "theta_noise", "v_z_bias", "v_z_noise"})
    def ch(n: str) -> ChannelError:
        return ChannelError(_num(f"{src}: sensors.{n}_bias", se.get(f"{n}_bias", 0.0)),
                            _num(f"{src}: sensors.{n}_noise", se.get(f"{n}_noise", 0.0)))
    sensors = SensorConfig(ch("q"), ch("theta"), ch("v_z"),
                           int(_num(f"{src}: sensors.seed", se.get("seed", 0), integer=True)))

    can = data.get("can", {})
    if not isinstance(can, dict):
        raise ConfigError(f"{src}: [can] must be a table")

    return RunConfig(name=name, controller=controller, arithmetic=arithmetic, backend=backend,
                     duration_s=float(duration), vehicle_file=vfile, tuning_file=tfile,
                     tuning_overrides=overrides, substeps=substeps, plant=pcfg, wind=wind,
                     uncertainty=uncertainty, sensors=sensors, can=dict(can))


def load_run_config(path: str | Path) -> RunConfig:
    """Read and validate a run config TOML file."""
    p = Path(path)
    return parse_run_config(read_toml(p), src=str(p), base=p.parent)
