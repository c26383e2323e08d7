"""`bilate show`: what happened in one recorded trial, read from its MCAP (reading side).

`read_world` takes from the file (docs/recording-spec.md):
- `/world`: every body's position (spoon = the bowl's inner bottom centre, fork = the tine
  tip, food = its centre) and every contact's normal force, one message per 1 ms sample;
- `/events`: the `phase` events (`detail` = "operator:lift", "partner:press", ...) and the
  judge's `verdict` ("success" or "<reason> at <t> s");
- the `bilate.run` metadata and the `scenario.toml` attachment.

Geometry. The recording holds no plate or table geometry as such: `Scene` derives it from
the `[world]` table of the attached `scenario.toml` as `crates/sim_touch/src/geometry.rs`
does (plate centres `plate_distance_m` from the nominal θ1 axis at `plate_*_theta1_rad`,
plate top `table_y_m + plate_height_m + plate_raise_m`, flat radius, sloped rim). Two things
are not in the file: the θ1 axis position (0, ·, -L1) with the Touch's upper arm L1 =
0.135 m (`dynamics::Geometry::default`), taken as a constant here, and — in a file without
the attachment or with keys missing from it — the world keys, which then take the defaults
of `sim_touch::scenario::WorldSpec` (`Scene.source` says which).

The drawing is `bilate.show_figures`; `show` writes the picture (PNG or GIF) beside the
trial by default, through a temporary file renamed into place, so no half-written picture is
ever left. Bad input raises `ShowError` (one line naming the file).
"""

from __future__ import annotations

import math
import os
import re
import tempfile
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

WORLD_TOPIC = "/world"
EVENTS_TOPIC = "/events"
RUN_METADATA = "bilate.run"
SCENARIO_ATTACHMENT = "scenario.toml"
MCAP_MAGIC = b"\x89MCAP0\r\n"
"""The first bytes of every MCAP file."""
L1_M = 0.135
"""The slave's upper-arm length [m]: its θ1 axis is the vertical through (0, ·, -L1)."""
WORLD_DEFAULTS: dict[str, float] = {
    "table_y_m": -0.175,
    "plate_height_m": 0.012,
    "plate_raise_m": 0.0,
    "plate_radius_m": 0.07,
    "plate_rim_height_m": 0.01,
    "plate_rim_width_m": 0.012,
    "plate_distance_m": 0.215,
    "plate_a_theta1_rad": 0.35,
    "plate_b_theta1_rad": -0.35,
}
"""`sim_touch::scenario::WorldSpec` defaults of the keys the picture needs."""
FORMATS: tuple[str, ...] = (".png", ".gif")
"""Output kinds, by file extension."""
DEFAULT_FRAMES = 70
"""GIF frames by default: one per 100 ms of a 7 s trial."""
MAX_FRAMES = 1000
"""Most GIF frames `show` draws."""


class ShowError(Exception):
    """Bad input to `bilate show`; the message is one line and names the file."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))


@dataclass(frozen=True)
class Scene:
    """The fixed world of a trial: table and plates A (pick-up) and B (destination)."""

    table_y_m: float
    """Table height [m] (world y, up)."""
    plate_top_y_m: float
    """Height of both plates' flat top surface [m]."""
    plate_height_m: float
    """Plate top above the table [m] (raise included)."""
    plate_radius_m: float
    """Flat radius of a plate [m]."""
    rim_width_m: float
    """Radial width of the sloped rim [m]."""
    rim_height_m: float
    """Rim height above the flat [m]."""
    plate_distance_m: float
    """Plate centres' distance from the θ1 axis [m]; the radius of the transport arc."""
    theta_a_rad: float
    """Arc angle of plate A [rad]."""
    theta_b_rad: float
    """Arc angle of plate B [rad]."""
    source: str
    """Where the values came from: "scenario.toml", or which keys took defaults."""

    @classmethod
    def from_scenario(cls, scenario: dict[str, Any]) -> Scene:
        """From a parsed scenario (its `[world]` table); missing keys take the defaults."""
        world = scenario.get("world", {}) if isinstance(scenario.get("world"), dict) else {}
        values, missing = {}, []
        for key, default in WORLD_DEFAULTS.items():
            value = world.get(key)
            if isinstance(value, bool) or not isinstance(value, int | float):
                missing.append(key)
                value = default
            values[key] = float(value)
        source = "scenario.toml"
        if missing:
            source = f"defaults for {', '.join(missing)}" if world else "defaults (no [world])"
        height = values["plate_height_m"] + values["plate_raise_m"]
        return cls(
            table_y_m=values["table_y_m"],
            plate_top_y_m=values["table_y_m"] + height,
            plate_height_m=height,
            plate_radius_m=values["plate_radius_m"],
            rim_width_m=values["plate_rim_width_m"],
            rim_height_m=values["plate_rim_height_m"],
            plate_distance_m=values["plate_distance_m"],
            theta_a_rad=values["plate_a_theta1_rad"],
            theta_b_rad=values["plate_b_theta1_rad"],
            source=source,
        )

    def plate_xz(self, theta_rad: float) -> tuple[float, float]:
        """Centre (x, z) [m] of the plate at arc angle `theta_rad`."""
        r = self.plate_distance_m
        return -r * math.sin(theta_rad), r * math.cos(theta_rad) - L1_M

    def arc_angle(self, p: np.ndarray) -> np.ndarray:
        """Angle about the θ1 axis of positions [..., 3] [rad] (plate A at `theta_a_rad`)."""
        return np.arctan2(-p[..., 0], p[..., 2] + L1_M)

    def arc_s(self, p: np.ndarray) -> np.ndarray:
        """Distance along the transport arc from plate A towards B [m] of positions [..., 3]."""
        sign = 1.0 if self.theta_a_rad >= self.theta_b_rad else -1.0
        return sign * self.plate_distance_m * (self.theta_a_rad - self.arc_angle(p))

    @property
    def arc_b_m(self) -> float:
        """Plate B's distance along the arc from plate A [m]."""
        return self.plate_distance_m * abs(self.theta_a_rad - self.theta_b_rad)


@dataclass(frozen=True)
class Phase:
    """One `phase` event."""

    t_s: float
    """Time from the first sample [s]."""
    actor: str
    """Who switched phase: "operator", "partner" (the text before ':'), or ""."""
    name: str
    """The phase entered ("lift", "press", ...)."""


@dataclass(frozen=True)
class TrialWorld:
    """What `bilate show` draws of one trial."""

    path: Path
    """The MCAP file."""
    t_s: np.ndarray
    """Sample times from the first sample [s], float64 [N]."""
    bodies: dict[str, np.ndarray]
    """Position [m] per body name ("spoon", "fork", "food"), float64 [N, 3]; NaN if absent."""
    contacts: dict[str, np.ndarray]
    """Normal force [N] per contact "a-b" ("food-spoon", "spoon-plate", ...), float64 [N]."""
    phases: tuple[Phase, ...]
    """The phase events in time order."""
    verdict: str
    """The verdict event's detail ("success", "dropped at 1.148 s"), "" if none."""
    metadata: dict[str, str]
    """The `bilate.run` record (empty if absent)."""
    scene: Scene
    """Table and plates."""

    @property
    def n_samples(self) -> int:
        """Number of `/world` samples."""
        return int(self.t_s.shape[0])

    @property
    def failure_t_s(self) -> float | None:
        """When the verdict says the trial failed [s], or None (success, no time)."""
        m = re.search(r" at (-?[0-9.]+) s$", self.verdict)
        return float(m.group(1)) if m and self.verdict != "success" else None


def _read(path: Path) -> tuple[list[tuple[int, dict]], list[tuple[int, dict]], dict, dict]:
    """(/world messages, /events messages, bilate.run, parsed scenario) of a file."""
    world: list[tuple[int, dict]] = []
    events: list[tuple[int, dict]] = []
    metadata: dict[str, str] = {}
    scenario: dict[str, Any] = {}
    try:
        with path.open("rb") as stream:
            from mcap.reader import make_reader

            from bilate.recording import MessageDecoder

            reader = make_reader(stream)
            decoder = MessageDecoder()
            topics = [WORLD_TOPIC, EVENTS_TOPIC]
            for schema, channel, message in reader.iter_messages(topics=topics):
                target = world if channel.topic == WORLD_TOPIC else events
                target.append((message.log_time, decoder.as_dict(schema, channel, message)))
            for record in reader.iter_metadata():
                if record.name == RUN_METADATA:
                    metadata = dict(record.metadata)
            for attachment in reader.iter_attachments():
                if attachment.name == SCENARIO_ATTACHMENT:
                    scenario = tomllib.loads(attachment.data.decode())
    except OSError as exc:
        raise ShowError(f"{path}: cannot read file ({exc.strerror or exc})") from None
    except Exception as exc:  # the mcap library raises many types on damaged input
        detail = type(exc).__name__ + (f": {exc}" if str(exc) else "")
        raise ShowError(f"{path}: corrupt or truncated MCAP ({detail})") from None
    return world, events, metadata, scenario


def read_world(path: str | os.PathLike[str]) -> TrialWorld:
    """Read the world of one trial; raises `ShowError` naming the file on bad input."""
    path = Path(path)
    check_input(path)
    world, events, metadata, scenario = _read(path)
    if not world:
        raise ShowError(f"{path}: no {WORLD_TOPIC} messages (not a recording of the simulation?)")
    world.sort(key=lambda item: item[0])
    t0 = world[0][0]
    n = len(world)
    bodies: dict[str, np.ndarray] = {}
    contacts: dict[str, np.ndarray] = {}
    try:
        for i, (_, msg) in enumerate(world):
            for body in msg["bodies"]:
                row = bodies.setdefault(body["name"], np.full((n, 3), np.nan))
                row[i] = [np.nan if v is None else float(v) for v in body["p"]]
            for contact in msg["contacts"]:
                key = f"{contact['a']}-{contact['b']}"
                force = contact["normal_force_n"]
                row = contacts.setdefault(key, np.full(n, np.nan))
                row[i] = np.nan if force is None else float(force)
        phases, verdict = [], ""
        for t_ns, msg in sorted(events, key=lambda item: item[0]):
            if msg["kind"] == "phase":
                actor, _, name = str(msg["detail"]).rpartition(":")
                phases.append(Phase((t_ns - t0) / 1e9, actor, name))
            elif msg["kind"] == "verdict":
                verdict = str(msg["detail"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ShowError(f"{path}: bad {WORLD_TOPIC} or {EVENTS_TOPIC} message ({exc!r})") from None
    return TrialWorld(
        path=path,
        t_s=np.array([(t - t0) / 1e9 for t, _ in world]),
        bodies=bodies,
        contacts=contacts,
        phases=tuple(phases),
        verdict=verdict,
        metadata=metadata,
        scene=Scene.from_scenario(scenario),
    )


def check_input(path: Path) -> None:
    """`ShowError` unless `path` is a regular file that starts like an MCAP file."""
    if not path.exists():
        raise ShowError(f"{path}: no such file")
    if not path.is_file():
        raise ShowError(f"{path}: not a regular file")
    try:
        with path.open("rb") as stream:
            head = stream.read(len(MCAP_MAGIC))
    except OSError as exc:
        raise ShowError(f"{path}: cannot read file ({exc.strerror or exc})") from None
    if head != MCAP_MAGIC:
        raise ShowError(f"{path}: not an MCAP file")


def output_path(trial: Path, out: Path | None, frames: int | None, force: bool) -> Path:
    """The checked output file (default: the trial's name with .png); `ShowError` if bad."""
    out = trial.with_suffix(".png") if out is None else out
    if out.suffix.lower() not in FORMATS:
        raise ShowError(f"{out}: unknown picture kind {out.suffix!r} (expected .png or .gif)")
    if frames is not None and out.suffix.lower() != ".gif":
        raise ShowError(f"{out}: --frames is for a .gif output only")
    if frames is not None and not 1 <= frames <= MAX_FRAMES:
        raise ShowError(f"--frames {frames}: expected 1 to {MAX_FRAMES}")
    if out.suffix.lower() == ".gif":
        try:
            import PIL  # noqa: F401  (matplotlib's PillowWriter needs it)
        except ImportError:
            raise ShowError(f"{out}: a .gif needs pillow, which is not installed") from None
    if out.exists() and not force:
        raise ShowError(f"{out}: exists (use --force to replace it)")
    if not out.parent.is_dir():
        raise ShowError(f"{out}: no such folder {out.parent}")
    return out


def show(
    trial: str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    frames: int | None = None,
    force: bool = False,
) -> tuple[Path, TrialWorld]:
    """Draw `trial` to `out` (PNG, or an animated GIF of `frames` frames); returns
    (the file written, what was read). Nothing is written on bad input."""
    trial = Path(trial)
    check_input(trial)
    target = output_path(trial, None if out is None else Path(out), frames, force)
    world = read_world(trial)
    from bilate import show_figures

    fd, tmp_name = tempfile.mkstemp(
        dir=target.parent, prefix=f".{target.name}.", suffix=target.suffix
    )
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        if target.suffix.lower() == ".gif":
            show_figures.gif(world, tmp, DEFAULT_FRAMES if frames is None else frames)
        else:
            show_figures.png(world, tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target, world


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
