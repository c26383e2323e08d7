"""`bilate show`'s pictures of one trial (matplotlib, Agg): a PNG and an animated GIF.

PNG: side view (height against the distance along the transport arc from plate A, plates in
section) and top view (x-z, looking down; z towards the user, down the page) of the spoon,
fork and food paths — each body its own hue, light to dark with time — with a numbered
marker at every phase event (operator's on the spoon, partner's on the fork); below, the
phases of operator and partner as a timeline (numbers as on the markers) and the contact
normal forces over time; the verdict in the title, a failure's time as a red line and a red
cross on the food. GIF: the two views animated, one frame per `frames`-th of the trial.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bilate.show import Scene, TrialWorld

BODIES: dict[str, tuple[str, str]] = {
    "spoon": ("Blues", "tab:blue"),
    "fork": ("Oranges", "tab:orange"),
    "food": ("Greens", "tab:green"),
}
"""Body → (colormap of its path over time, colour of its marker)."""
FORCES: tuple[tuple[str, str], ...] = (
    ("food-spoon", "tab:blue"),
    ("food-fork", "tab:orange"),
    ("spoon-plate", "tab:purple"),
    ("food-plate_a", "tab:olive"),
    ("food-plate_b", "tab:green"),
    ("food-table", "tab:red"),
)
"""Contact traces of the force panel, in this order (those the file has)."""
PNG_SIZE_IN = (14.0, 10.0)
"""Figure size of the PNG [in]."""
PNG_DPI = 100
"""PNG resolution: the PNG is 1400 x 1000 pixels."""
GIF_SIZE_IN = (11.0, 4.6)
"""Figure size of a GIF frame [in]."""
GIF_DPI = 72
"""GIF resolution: 792 x 331 pixels per frame."""
GIF_FRAME_S = 0.1
"""Display time of one GIF frame [s]."""
FAILURE_BODY = {"collided": "spoon", "wrong_direction": "spoon", "stalled": "spoon"}
"""Failure reason → the body its red cross marks (others: the food)."""
FAILURE_TRACE = {"collided": "spoon-plate", "dropped": "food-table"}
"""Failure reason → the force trace drawn on top of the others."""
ACTOR_MARKER = {"operator": ("spoon", "s"), "partner": ("fork", "^")}
"""Actor → (the body its phase markers sit on, marker shape)."""


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _mm(x: np.ndarray) -> np.ndarray:
    return 1000.0 * x


def _title(world: TrialWorld) -> tuple[str, str]:
    meta = world.metadata
    parts = [meta.get("scenario_name", ""), meta.get("method", "")]
    parts.append(f"seed {meta['seed']}" if "seed" in meta else "")
    head = " · ".join(p for p in parts if p) or world.path.name
    verdict = world.verdict or "no verdict recorded"
    colour = "tab:green" if world.verdict == "success" else "tab:red"
    return f"{head} — {world.path.name} — verdict: {verdict}", colour


def _draw_scene_side(ax: Any, scene: Scene) -> None:
    r, e = scene.plate_radius_m, scene.plate_radius_m + scene.rim_width_m
    xs = np.array([-e - 0.003, -e, -r, r, e, e + 0.003])
    ys = np.array([-scene.plate_height_m, scene.rim_height_m, 0, 0, scene.rim_height_m, 0])
    ys[-1] = -scene.plate_height_m
    for label, s0 in (("A", 0.0), ("B", scene.arc_b_m)):
        ax.fill(_mm(s0 + xs), _mm(scene.plate_top_y_m + ys), color="0.85", ec="0.5", lw=0.8)
        ax.text(_mm(s0), _mm(scene.table_y_m) + 2, f"plate {label}", ha="center", fontsize=9)
    ax.axhline(_mm(scene.table_y_m), color="0.4", lw=1.5)
    ax.set_xlabel("distance along the transport arc from plate A [mm]")
    ax.set_ylabel("height y [mm]")


def _draw_scene_top(ax: Any, scene: Scene) -> None:
    plt = _plt()
    for label, theta in (("A", scene.theta_a_rad), ("B", scene.theta_b_rad)):
        x, z = scene.plate_xz(theta)
        outer = scene.plate_radius_m + scene.rim_width_m
        ax.add_patch(plt.Circle((_mm(x), _mm(z)), _mm(outer), fc="0.92", ec="0.5", lw=0.8))
        ax.add_patch(plt.Circle((_mm(x), _mm(z)), _mm(scene.plate_radius_m), fc="0.85", ec="none"))
        ax.text(
            _mm(x), _mm(z) + _mm(outer) + 4, f"plate {label}", ha="center", va="top", fontsize=9
        )
    arc = np.linspace(scene.theta_a_rad, scene.theta_b_rad, 50)
    rho = scene.plate_distance_m
    ax.plot(_mm(-rho * np.sin(arc)), _mm(rho * np.cos(arc) - 0.135), ":", color="0.5", lw=0.8)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm] (towards the user ↓)")


def _view_xy(world: TrialWorld, p: np.ndarray, side: bool) -> tuple[np.ndarray, np.ndarray]:
    if side:
        return _mm(world.scene.arc_s(p)), _mm(p[..., 1])
    return _mm(p[..., 0]), _mm(p[..., 2])


def _in_view(world: TrialWorld) -> dict[str, np.ndarray]:
    """Per body, the samples inside the region drawn: within 150 mm of the plates (top view)
    and from the table to 250 mm above it (a ball that rolls away leaves the picture)."""
    scene = world.scene
    centres = np.array([scene.plate_xz(scene.theta_a_rad), scene.plate_xz(scene.theta_b_rad)])
    reach = scene.plate_radius_m + scene.rim_width_m + 0.15
    lo, hi = centres.min(axis=0) - reach, centres.max(axis=0) + reach
    out = {}
    for name, p in world.bodies.items():
        xz = p[:, [0, 2]]
        inside = np.all((xz >= lo) & (xz <= hi), axis=1)
        y = p[:, 1] - scene.table_y_m
        out[name] = inside & (y >= -0.05) & (y <= 0.25)
    return out


def _limits(world: TrialWorld, side: bool) -> tuple[tuple[float, float], tuple[float, float]]:
    """(x, y) limits [mm] of a view: the plates and every body sample in view."""
    scene = world.scene
    e = scene.plate_radius_m + scene.rim_width_m + 0.01
    if side:
        xs, ys = [_mm(-e), _mm(scene.arc_b_m + e)], [_mm(scene.table_y_m - 0.005)]
    else:
        centres = np.array([scene.plate_xz(scene.theta_a_rad), scene.plate_xz(scene.theta_b_rad)])
        xs = list(_mm(np.concatenate([centres[:, 0] - e, centres[:, 0] + e])))
        ys = list(_mm(np.concatenate([centres[:, 1] - e, centres[:, 1] + e + 0.01])))
    for name, mask in _in_view(world).items():
        x, y = _view_xy(world, world.bodies[name][mask], side)
        xs.extend(x[np.isfinite(x)])
        ys.extend(y[np.isfinite(y)])
    pad_x, pad_y = 0.04 * (max(xs) - min(xs)), 0.06 * (max(ys) - min(ys))
    return (min(xs) - pad_x, max(xs) + pad_x), (min(ys) - pad_y, max(ys) + pad_y)


def _phase_labels(world: TrialWorld, side: bool, span: tuple[float, float]) -> list[tuple]:
    """(actor, x, y, "1,2") per group of an actor's consecutive phases at one place."""
    groups: list[tuple] = []
    for k, phase in enumerate(world.phases, 1):
        body, _ = ACTOR_MARKER.get(phase.actor, ("spoon", "o"))
        if body not in world.bodies:
            continue
        i = min(int(np.searchsorted(world.t_s, phase.t_s)), world.n_samples - 1)
        x, y = _view_xy(world, world.bodies[body][i], side)
        last = next((g for g in reversed(groups) if g[0] == phase.actor), None)
        if last and abs(last[1] - x) < 0.02 * span[0] and abs(last[2] - y) < 0.03 * span[1]:
            groups[groups.index(last)] = (*last[:3], f"{last[3]},{k}")
        else:
            groups.append((phase.actor, x, y, str(k)))
    return groups


def _paths(ax: Any, world: TrialWorld, side: bool) -> None:
    from matplotlib.collections import LineCollection

    plt = _plt()
    (x0, x1), (y0, y1) = _limits(world, side)
    for name, (cmap, colour) in BODIES.items():
        if name not in world.bodies:
            continue
        x, y = _view_xy(world, world.bodies[name], side)
        seg = np.stack([np.column_stack([x[:-1], y[:-1]]), np.column_stack([x[1:], y[1:]])], 1)
        shade = 0.45 + 0.55 * world.t_s[:-1] / max(world.t_s[-1], 1e-9)
        ax.add_collection(LineCollection(seg, colors=plt.get_cmap(cmap)(shade), lw=1.6))
        ax.plot([], [], color=colour, lw=2, label=name)
    for actor, x, y, label in _phase_labels(world, side, (x1 - x0, y1 - y0)):
        body, marker = ACTOR_MARKER.get(actor, ("spoon", "o"))
        ax.plot(x, y, marker, ms=7, mfc="white", mec=BODIES[body][1], mew=1.5)
        left = actor == "operator"
        ax.annotate(
            label,
            (x, y),
            xytext=(-6 if left else 6, 0),
            textcoords="offset points",
            ha="right" if left else "left",
            va="center",
            fontsize=8,
            fontweight="bold",
            color=BODIES[body][1],
        )
    failure, body = world.failure_t_s, FAILURE_BODY.get(world.verdict.split(" ")[0], "food")
    if failure is not None and body in world.bodies:
        i = min(np.searchsorted(world.t_s, failure), world.n_samples - 1)
        x, y = _view_xy(world, world.bodies[body][i], side)
        ax.plot(x, y, "x", color="tab:red", ms=14, mew=3, label=f"failure ({body})")
    _frame(ax, world, side)


def _frame(ax: Any, world: TrialWorld, side: bool) -> None:
    """The view's limits (top view: z down the page) and grid."""
    (x0, x1), (y0, y1) = _limits(world, side)
    ax.set_xlim(x0, x1)
    ax.set_ylim((y0, y1) if side else (y1, y0))
    ax.grid(alpha=0.3)


def _left_view(world: TrialWorld) -> str:
    """A line "food leaves the view at 1.06 s, ends at (x, y, z) m" per body that does."""
    notes = []
    for name, mask in _in_view(world).items():
        gone = np.flatnonzero(~mask)
        if gone.size:
            end = ", ".join(f"{v:.2f}" for v in world.bodies[name][-1])
            notes.append(f"{name} leaves the view at {world.t_s[gone[0]]:.2f} s, ends at ({end}) m")
    return "\n".join(notes)


def _timeline(ax: Any, world: TrialWorld) -> None:
    end = float(world.t_s[-1])
    lanes = ("operator", "partner")
    for lane, actor in enumerate(lanes):
        mine = [(k, p) for k, p in enumerate(world.phases, 1) if p.actor == actor]
        for j, (k, phase) in enumerate(mine):
            stop = mine[j + 1][1].t_s if j + 1 < len(mine) else end
            colour = BODIES[ACTOR_MARKER[actor][0]][1]
            ax.barh(
                lane,
                stop - phase.t_s,
                left=phase.t_s,
                height=0.8,
                color=colour,
                alpha=0.25 + 0.5 * (j % 2),
                ec="white",
            )
            label = f"{k} {phase.name}"
            if (stop - phase.t_s) < 0.045 * len(label) * end / 7.0:
                label = str(k)
            ax.text((phase.t_s + stop) / 2, lane, label, ha="center", va="center", fontsize=8)
    ax.set_yticks(range(len(lanes)), lanes)
    ax.set_ylim(-0.5, len(lanes) - 0.5)
    ax.invert_yaxis()
    ax.set_title("phases (numbers as on the path markers)", fontsize=9, loc="left")


def _forces(ax: Any, world: TrialWorld) -> None:
    failed = FAILURE_TRACE.get(world.verdict.split(" ")[0]) if world.failure_t_s else None
    for key, colour in FORCES:
        if key in world.contacts:
            on_top = {"lw": 1.6, "zorder": 3} if key == failed else {"lw": 1.0}
            ax.plot(world.t_s, world.contacts[key], color=colour, label=key, **on_top)
    for phase in world.phases:
        ax.axvline(phase.t_s, color="0.7", lw=0.6, ls="--")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("contact normal force [N]")
    peak = max((np.nanmax(f) for f in world.contacts.values() if np.isfinite(f).any()), default=1)
    ax.set_ylim(-0.03 * peak, 1.25 * peak)
    ax.legend(fontsize=8, ncol=len(FORCES), loc="lower right", bbox_to_anchor=(1.0, 1.0))
    ax.grid(alpha=0.3)


def png(world: TrialWorld, path: Path) -> Path:
    """The still picture of `world` (see the module docstring), PNG_SIZE_IN at PNG_DPI."""
    plt = _plt()
    fig = plt.figure(figsize=PNG_SIZE_IN, dpi=PNG_DPI)
    grid = fig.add_gridspec(3, 2, height_ratios=(3.2, 0.7, 2.0), width_ratios=(1.6, 1.0))
    side, top = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1])
    timeline = fig.add_subplot(grid[1, :])
    forces = fig.add_subplot(grid[2, :], sharex=timeline)
    _draw_scene_side(side, world.scene)
    _draw_scene_top(top, world.scene)
    _paths(side, world, side=True)
    _paths(top, world, side=False)
    side.set_title("side view (light → dark = time; □ operator, △ partner phase)", fontsize=10)
    top.set_title("top view", fontsize=10)
    side.legend(fontsize=8, loc="upper right")
    _timeline(timeline, world)
    _forces(forces, world)
    failure = world.failure_t_s
    if failure is not None:
        for ax in (timeline, forces):
            ax.axvline(failure, color="tab:red", lw=2, alpha=0.5, zorder=0)
        forces.annotate(
            world.verdict,
            (failure, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(4, -12),
            textcoords="offset points",
            color="tab:red",
            bbox={"fc": "white", "ec": "none", "alpha": 0.8},
        )
    forces.set_xlim(0, world.t_s[-1])
    title, colour = _title(world)
    fig.suptitle(title, color=colour, fontsize=13)
    fig.text(0.01, 0.005, f"plates from {world.scene.source}", fontsize=7, color="0.4")
    if note := _left_view(world):
        top.text(
            0.02,
            0.02,
            note,
            transform=top.transAxes,
            fontsize=8,
            color="tab:red",
            bbox={"fc": "white", "ec": "none", "alpha": 0.8},
        )
    fig.tight_layout(rect=(0, 0.01, 1, 1))
    fig.savefig(path, format="png", dpi=PNG_DPI)
    plt.close(fig)
    return path


def gif(world: TrialWorld, path: Path, frames: int) -> Path:
    """`frames` frames of the two views, frame k at time (k+1)/frames of the trial."""
    from matplotlib.animation import PillowWriter

    plt = _plt()
    fig, axes = plt.subplots(
        1, 2, figsize=GIF_SIZE_IN, dpi=GIF_DPI, gridspec_kw={"width_ratios": (1.6, 1.0)}
    )
    _draw_scene_side(axes[0], world.scene)
    _draw_scene_top(axes[1], world.scene)
    artists = []
    for ax, side in zip(axes, (True, False), strict=True):
        for name, (_, colour) in BODIES.items():
            if name in world.bodies:
                x, y = _view_xy(world, world.bodies[name], side)
                (trail,) = ax.plot([], [], color=colour, lw=1.2, alpha=0.6)
                (dot,) = ax.plot([], [], "o", color=colour, ms=7, label=name)
                artists.append((trail, dot, x, y))
        _frame(ax, world, side)
    axes[0].legend(fontsize=8, loc="upper right")
    title, colour = _title(world)
    head = fig.suptitle("", fontsize=10)
    fig.tight_layout()
    writer = PillowWriter(fps=1.0 / GIF_FRAME_S)
    with writer.saving(fig, str(path), GIF_DPI):
        for k in range(frames):
            t = world.t_s[-1] * (k + 1) / frames
            i = min(int(np.searchsorted(world.t_s, t)), world.n_samples - 1)
            for trail, dot, x, y in artists:
                trail.set_data(x[: i + 1], y[: i + 1])
                dot.set_data(x[i : i + 1], y[i : i + 1])
            now = {p.actor: p.name for p in world.phases if p.t_s <= t}
            doing = " · ".join(f"{a}: {n}" for a, n in sorted(now.items()))
            text = f"t = {t:.2f} s   {doing}"
            if k == frames - 1:
                text, head_colour = title, colour
            else:
                head_colour = "black"
            head.set_text(text)
            head.set_color(head_colour)
            writer.grab_frame()
    plt.close(fig)
    return path
