"""Pictures of the world: the field, a scene, an RGB frame, an episode plot and a GIF.

Everything draws on :class:`matplotlib.figure.Figure` objects with the Agg canvas; no
pyplot, no backend switch and no global figure registry, so nothing leaks between
calls and the module is safe in headless workers and inside a user's own plotting.

Drawing conventions (metres on both axes, equal aspect):

- the field: RoboCup SSL division B markings (:func:`draw_field`);
- obstacles: a translucent dark disc of the keep-out radius with a dashed ring at its
  edge around a small solid core; paths of chasing obstacles as faint lines;
- targets: circles of the target radius, numbered with the visiting order (1..M) when
  there is one agent, with the target index (0..M-1, as in ``agent_targets``) when there
  are several; a target every agent has reached is drawn faded, an agent's current
  target with a thicker edge;
- agents: discs of their radius, one colour per agent, with their path so far; an agent
  in collision has a red edge; an agent that is done is faded.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon, Rectangle
from matplotlib.text import Text
from PIL import Image

from sb3_robosoccer.common.fileio import atomic_path
from sb3_robosoccer.sim.domains import DomainConfig
from sb3_robosoccer.sim.episode import Episode
from sb3_robosoccer.sim.world import WorldState

__all__ = [
    "SceneArtists",
    "animate_episode",
    "draw_field",
    "draw_scene",
    "frame_steps",
    "plot_episode",
    "render_rgb",
]

# RoboCup SSL division B, in metres (scaled with the configured field).
SSL_LENGTH = 9.0
SSL_WIDTH = 6.0
SSL_RUNOFF = 0.3
SSL_CENTER_RADIUS = 0.5
SSL_DEFENSE_DEPTH = 1.0
SSL_DEFENSE_WIDTH = 2.0
SSL_GOAL_WIDTH = 1.0
SSL_GOAL_DEPTH = 0.18

PITCH_COLOR = "#3a8f3f"
RUNOFF_COLOR = "#2f7834"
GOAL_COLOR = "#245c28"
LINE_COLOR = "white"
OBSTACLE_COLOR = "#1c2226"
TARGET_COLOR = "#ffd54f"
TARGET_FILL = (1.0, 0.84, 0.31, 0.55)
TARGET_FILL_FADED = (1.0, 0.84, 0.31, 0.18)
COLLISION_COLOR = "#e00000"
AGENT_COLORS = (
    "#1f77b4",
    "#ff7f0e",
    "#e377c2",
    "#17becf",
    "#9467bd",
    "#f6e05e",
    "#8c564b",
    "#ffffff",
    "#7f7f7f",
    "#bcbd22",
)
OBSTACLE_CORE_RADIUS = 0.09  # an SSL robot's radius; the keep-out disc is larger


def agent_color(a: int) -> str:
    """The colour of agent ``a`` (cycles after ten agents)."""
    return AGENT_COLORS[a % len(AGENT_COLORS)]


def _scale(config: DomainConfig) -> float:
    return min(config.field.length / SSL_LENGTH, config.field.width / SSL_WIDTH)


def _runoff(config: DomainConfig) -> float:
    return SSL_RUNOFF * _scale(config)


def draw_field(ax: Axes, config: DomainConfig) -> None:
    """Draw the RoboCup SSL division B field, scaled to ``config.field``, on ``ax``.

    Green pitch with a run-off border (0.3 m), white boundary, halfway line, centre
    circle (radius 0.5 m) and centre mark, defense areas (1 m deep, 2 m wide) at both
    ends and goals (1 m wide, 0.18 m deep) outside the boundary. Lengths are those of a
    9 x 6 m field multiplied by ``min(length / 9, width / 6)``, so circles stay circles
    on other field sizes. Sets equal aspect and the limits to the field plus run-off.
    """
    L, W = config.field.length, config.field.width
    s = _scale(config)
    b = _runoff(config)
    lw = 1.2
    line = dict(color=LINE_COLOR, linewidth=lw, zorder=1.0, solid_capstyle="butt")
    ax.add_patch(
        Rectangle((-b, -b), L + 2 * b, W + 2 * b, facecolor=RUNOFF_COLOR, edgecolor="none", zorder=0)
    )
    ax.add_patch(Rectangle((0, 0), L, W, facecolor=PITCH_COLOR, edgecolor="none", zorder=0.1))
    ax.add_patch(Rectangle((0, 0), L, W, fill=False, edgecolor=LINE_COLOR, linewidth=lw, zorder=1.0))
    ax.add_line(Line2D([L / 2, L / 2], [0, W], **line))
    ax.add_patch(
        Circle(
            (L / 2, W / 2), SSL_CENTER_RADIUS * s, fill=False, edgecolor=LINE_COLOR, linewidth=lw, zorder=1
        )
    )
    ax.add_patch(Circle((L / 2, W / 2), 0.04 * s, facecolor=LINE_COLOR, edgecolor="none", zorder=1))
    depth, half_def = SSL_DEFENSE_DEPTH * s, SSL_DEFENSE_WIDTH * s / 2
    half_goal, goal_depth = SSL_GOAL_WIDTH * s / 2, SSL_GOAL_DEPTH * s
    for x0, sign in ((0.0, 1.0), (L, -1.0)):
        ax.add_line(
            Line2D(
                [x0, x0 + sign * depth, x0 + sign * depth, x0],
                [W / 2 - half_def, W / 2 - half_def, W / 2 + half_def, W / 2 + half_def],
                **line,
            )
        )
        corners = [
            (x0, W / 2 - half_goal),
            (x0 - sign * goal_depth, W / 2 - half_goal),
            (x0 - sign * goal_depth, W / 2 + half_goal),
            (x0, W / 2 + half_goal),
        ]
        ax.add_patch(Polygon(corners, closed=True, facecolor=GOAL_COLOR, edgecolor="none", zorder=0.5))
        ax.add_line(Line2D(*zip(*corners, strict=True), color="#dddddd", linewidth=2.0, zorder=1.1))
    ax.set_xlim(-b, L + b)
    ax.set_ylim(-b, W + b)
    ax.set_aspect("equal")


def _collisions(
    agent_pos: np.ndarray,
    agent_radius: np.ndarray,
    obstacle_pos: np.ndarray,
    obstacle_radius: np.ndarray,
    in_play: np.ndarray,
) -> np.ndarray:
    """(A,) agents in play overlapping an obstacle or another agent in play (SPEC)."""
    A = agent_pos.shape[0]
    hit = np.zeros(A, dtype=bool)
    if obstacle_pos.shape[0]:
        d = np.linalg.norm(agent_pos[:, None] - obstacle_pos[None], axis=-1)
        hit |= (d < agent_radius[:, None] + obstacle_radius[None]).any(axis=1)
    if A > 1:
        d = np.linalg.norm(agent_pos[:, None] - agent_pos[None], axis=-1)
        near = (d < agent_radius[:, None] + agent_radius[None]) & ~np.eye(A, dtype=bool) & in_play[None]
        hit |= near.any(axis=1)
    return hit & in_play


class SceneArtists:
    """The artists of one problem's scene, created once and moved by :meth:`update`.

    :param ax: the axes to draw on (draw the field first)
    :param config: the domain
    :param agent_radius: (A,) agent radii
    :param obstacle_radius: (O,) obstacle keep-out radii
    :param obstacle_chases: (O,) chased agent per obstacle, -1 for static ones
    :param target_pos: (M, 2) target centres
    :param agent_targets: (A, M) visiting orders
    :param target_radius: the targets' radius (default ``config.target_radius``)
    :param trails: draw the paths of agents and chasing obstacles
    :param start: (A, 2) start positions to mark, or ``None`` for no start markers
    :param fade_reached: fade the targets every agent has reached
    """

    def __init__(
        self,
        ax: Axes,
        config: DomainConfig,
        agent_radius: np.ndarray,
        obstacle_radius: np.ndarray,
        obstacle_chases: np.ndarray,
        target_pos: np.ndarray,
        agent_targets: np.ndarray,
        target_radius: float | None = None,
        trails: bool = True,
        start: np.ndarray | None = None,
        fade_reached: bool = True,
    ) -> None:
        self.ax = ax
        self.config = config
        self.agent_radius = np.asarray(agent_radius, dtype=float)
        self.obstacle_radius = np.asarray(obstacle_radius, dtype=float)
        self.obstacle_chases = np.asarray(obstacle_chases)
        self.target_pos = np.asarray(target_pos, dtype=float)
        self.agent_targets = np.asarray(agent_targets)
        self.trails = trails
        self.fade_reached = fade_reached
        A, O, M = len(self.agent_radius), len(self.obstacle_radius), len(self.target_pos)
        r_t = float(config.target_radius if target_radius is None else target_radius)

        self.obstacle_trails: list[Line2D] = []
        self.obstacle_discs: list[Circle] = []
        self.obstacle_cores: list[Circle] = []
        for o in range(O):
            if trails and self.obstacle_chases[o] >= 0:
                (trail,) = ax.plot([], [], color=OBSTACLE_COLOR, alpha=0.3, linewidth=1.0, zorder=2)
                self.obstacle_trails.append(trail)
            r_o = float(self.obstacle_radius[o])
            disc = Circle(
                (0, 0),
                r_o,
                facecolor=(0.11, 0.13, 0.15, 0.45),
                edgecolor=OBSTACLE_COLOR,
                linestyle=(0, (4, 3)),
                linewidth=1.0,
                zorder=3,
            )
            core = Circle(
                (0, 0), min(OBSTACLE_CORE_RADIUS * _scale(config), r_o), color=OBSTACLE_COLOR, zorder=3.1
            )
            ax.add_patch(disc)
            ax.add_patch(core)
            self.obstacle_discs.append(disc)
            self.obstacle_cores.append(core)

        # Targets: labelled with the visiting order for one agent, the index otherwise.
        labels = [str(m) for m in range(M)]
        if A == 1:
            for k, m in enumerate(self.agent_targets[0]):
                labels[int(m)] = str(k + 1)
        self.target_discs: list[Circle] = []
        self.target_labels: list[Text] = []
        for m in range(M):
            disc = Circle(
                tuple(self.target_pos[m]),
                r_t,
                facecolor=TARGET_FILL,
                edgecolor=TARGET_COLOR,
                linewidth=1.2,
                zorder=2.5,
            )
            ax.add_patch(disc)
            label = ax.text(
                *self.target_pos[m],
                labels[m],
                ha="center",
                va="center",
                fontsize=9,
                fontweight="bold",
                color="#222222",
                zorder=2.6,
            )
            self.target_discs.append(disc)
            self.target_labels.append(label)

        self.agent_trails: list[Line2D] = []
        self.agent_discs: list[Circle] = []
        self.start_markers: list[Line2D] = []
        for a in range(A):
            color = agent_color(a)
            if trails:
                (trail,) = ax.plot([], [], color=color, linewidth=1.6, alpha=0.9, zorder=4)
                self.agent_trails.append(trail)
            if start is not None:
                (marker,) = ax.plot(
                    [start[a][0]],
                    [start[a][1]],
                    marker="s",
                    markersize=6,
                    markerfacecolor=color,
                    markeredgecolor="white",
                    linestyle="none",
                    zorder=4.5,
                )
                self.start_markers.append(marker)
            disc = Circle(
                (0, 0),
                float(self.agent_radius[a]),
                facecolor=color,
                edgecolor="black",
                linewidth=0.8,
                zorder=5,
            )
            ax.add_patch(disc)
            self.agent_discs.append(disc)

        self.info = ax.text(
            0.01,
            0.99,
            "",
            transform=ax.transAxes,
            ha="left",
            va="top",
            fontsize=8,
            color="white",
            zorder=6,
        )

    @classmethod
    def for_episode(
        cls,
        ax: Axes,
        episode: Episode,
        trails: bool = True,
        start_markers: bool = False,
        fade_reached: bool = True,
    ) -> SceneArtists:
        """The scene of ``episode``'s problem (not yet placed at any step)."""
        return cls(
            ax,
            episode.config,
            episode.agent_radius,
            episode.obstacle_radius,
            episode.obstacle_chases,
            episode.target_pos,
            episode.agent_targets,
            target_radius=episode.target_radius,
            trails=trails,
            start=episode.agent_pos[0] if start_markers else None,
            fade_reached=fade_reached,
        )

    def update(
        self,
        agent_path: np.ndarray,
        obstacle_path: np.ndarray,
        progress: np.ndarray,
        collided: np.ndarray,
        info: str = "",
    ) -> list[Artist]:
        """Place the scene at the last row of the paths; returns the changed artists.

        :param agent_path: (k+1, A, 2) agent positions up to now (the last row is now)
        :param obstacle_path: (k+1, O, 2) obstacle positions up to now
        :param progress: (A,) targets each agent has reached
        :param collided: (A,) agents to draw in collision
        :param info: a line of text in the top-left corner
        """
        changed: list[Artist] = []
        M = len(self.target_pos)
        done = np.asarray(progress) >= M
        chasing = np.flatnonzero(self.obstacle_chases >= 0) if self.trails else np.empty(0, int)
        for trail, o in zip(self.obstacle_trails, chasing, strict=True):
            trail.set_data(obstacle_path[:, o, 0], obstacle_path[:, o, 1])
            changed.append(trail)
        for o, (disc, core) in enumerate(zip(self.obstacle_discs, self.obstacle_cores, strict=True)):
            center = (float(obstacle_path[-1, o, 0]), float(obstacle_path[-1, o, 1]))
            disc.set_center(center)
            core.set_center(center)
            changed += [disc, core]

        reached_by_all = np.ones(M, dtype=bool)
        current = np.zeros(M, dtype=bool)
        for a, order in enumerate(self.agent_targets):
            k = int(progress[a])
            seen = np.zeros(M, dtype=bool)
            seen[order[:k]] = True
            reached_by_all &= seen
            if k < M:
                current[order[k]] = True
        for m, (disc, label) in enumerate(zip(self.target_discs, self.target_labels, strict=True)):
            faded = self.fade_reached and reached_by_all[m]
            disc.set_facecolor(TARGET_FILL_FADED if faded else TARGET_FILL)
            disc.set_edgecolor((1.0, 0.84, 0.31, 0.5) if faded else TARGET_COLOR)
            disc.set_linewidth(2.2 if current[m] else 1.2)
            label.set_alpha(0.45 if faded else 1.0)
            changed += [disc, label]

        for a, disc in enumerate(self.agent_discs):
            disc.set_center((float(agent_path[-1, a, 0]), float(agent_path[-1, a, 1])))
            disc.set_alpha(0.35 if done[a] else 1.0)
            if collided[a]:
                disc.set_edgecolor(COLLISION_COLOR)
                disc.set_linewidth(2.4)
            else:
                disc.set_edgecolor("black")
                disc.set_linewidth(0.8)
            changed.append(disc)
        for a, trail in enumerate(self.agent_trails):
            trail.set_data(agent_path[:, a, 0], agent_path[:, a, 1])
            trail.set_alpha(0.45 if done[a] else 0.9)
            changed.append(trail)
        self.info.set_text(info)
        changed.append(self.info)
        return changed

    def show_episode_step(self, episode: Episode, step: int, info: bool = False) -> list[Artist]:
        """Place the scene at ``step`` of ``episode`` (0 is the start, T the end)."""
        if not 0 <= step <= episode.n_steps:
            raise ValueError(f"step must be in [0, {episode.n_steps}], got {step}")
        first = 0 if self.trails else step
        collided = episode.collided[step - 1] if step > 0 else np.zeros(episode.n_agents, dtype=bool)
        text = ""
        if info:
            total = episode.n_agents * episode.n_targets
            text = (
                f"step {step}/{episode.n_steps}   targets {int(episode.progress[step].sum())}/{total}"
                f"   collisions {int(episode.collided[:step].sum())}"
            )
        return self.update(
            episode.agent_pos[first : step + 1],
            episode.obstacle_pos[first : step + 1],
            episode.progress[step],
            collided,
            text,
        )


def draw_scene(
    ax: Axes,
    episode: Episode,
    step: int,
    trails: bool = True,
    *,
    start_markers: bool = False,
    info: bool = False,
    fade_reached: bool = True,
) -> SceneArtists:
    """Draw ``episode`` as it was after ``step`` steps on ``ax`` (draw the field first).

    :param step: 0 (the start) to ``episode.n_steps`` (the end)
    :param trails: draw the agents' paths and chasing obstacles' paths up to ``step``
    :param start_markers: mark the agents' start positions with squares
    :param info: write step, targets reached and collisions so far in the corner
    :param fade_reached: fade the targets every agent has reached by ``step``
    :return: the scene's artists; :meth:`SceneArtists.show_episode_step` moves them
    :raises ValueError: ``step`` is out of range
    """
    scene = SceneArtists.for_episode(
        ax, episode, trails=trails, start_markers=start_markers, fade_reached=fade_reached
    )
    scene.show_episode_step(episode, step, info=info)
    return scene


def _field_axes(fig: Figure, config: DomainConfig, rect: Sequence[float] = (0, 0, 1, 1)) -> Axes:
    ax = fig.add_axes(tuple(rect))
    draw_field(ax, config)
    ax.set_axis_off()
    return ax


def render_rgb(
    config: DomainConfig,
    state: WorldState,
    index: int = 0,
    agent_trail: np.ndarray | None = None,
    obstacle_trail: np.ndarray | None = None,
    size: tuple[int, int] = (720, 480),
) -> np.ndarray:
    """An (H, W, 3) uint8 image of world ``index`` of a batched state.

    This is what the Gymnasium env returns for ``render_mode="rgb_array"``. Agents in
    play that overlap an obstacle or a teammate in play are drawn with a red edge.

    :param config: the domain
    :param state: a batched state (B worlds)
    :param index: the world to draw
    :param agent_trail: (T, A, 2) past agent positions (oldest first), drawn as paths
    :param obstacle_trail: (T, O, 2) past obstacle positions (paths of chasing obstacles)
    :param size: (W, H) of the image in pixels
    :raises IndexError: ``index`` is not a world of ``state``
    :raises ValueError: ``size`` is not positive or a trail has the wrong shape
    """
    width, height = int(size[0]), int(size[1])
    if width <= 0 or height <= 0:
        raise ValueError(f"size must be positive (W, H), got {size}")
    B = state.n_worlds
    if not -B <= index < B:
        raise IndexError(f"world index {index} out of range for {B} worlds")
    agent_pos = state.agent_pos[index]
    obstacle_pos = state.obstacle_pos[index]
    agent_path = _with_trail(agent_pos, agent_trail, "agent_trail")
    obstacle_path = _with_trail(obstacle_pos, obstacle_trail, "obstacle_trail")
    progress = state.agent_progress[index]
    M = state.target_pos.shape[1]
    in_play = progress < M
    collided = _collisions(
        agent_pos, state.agent_radius[index], obstacle_pos, state.obstacle_radius[index], in_play
    )

    dpi = 100
    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi, facecolor=RUNOFF_COLOR)
    canvas = FigureCanvasAgg(fig)
    ax = _field_axes(fig, config)
    scene = SceneArtists(
        ax,
        config,
        state.agent_radius[index],
        state.obstacle_radius[index],
        state.obstacle_chases[index],
        state.target_pos[index],
        state.agent_targets[index],
        trails=agent_trail is not None or obstacle_trail is not None,
    )
    total = int(np.prod(state.agent_targets.shape[1:]))
    scene.update(
        agent_path,
        obstacle_path,
        progress,
        collided,
        f"step {int(state.t[index])}   targets {int(progress.sum())}/{total}",
    )
    canvas.draw()
    image = np.asarray(canvas.buffer_rgba())[..., :3]
    return _fit(image, height, width)


def _with_trail(now: np.ndarray, trail: np.ndarray | None, name: str) -> np.ndarray:
    if trail is None or len(trail) == 0:
        return now[None]
    trail = np.asarray(trail, dtype=float)
    if trail.ndim != 3 or trail.shape[1:] != now.shape:
        raise ValueError(f"{name} must have shape (T, {now.shape[0]}, 2), got {trail.shape}")
    return np.concatenate([trail, now[None]], axis=0)


def _fit(image: np.ndarray, height: int, width: int) -> np.ndarray:
    """Crop or edge-pad to exactly (height, width, 3) (guards against rounding)."""
    image = image[:height, :width]
    pad_h, pad_w = height - image.shape[0], width - image.shape[1]
    if pad_h or pad_w:
        image = np.pad(image, ((0, pad_h), (0, pad_w), (0, 0)), mode="edge")
    return np.ascontiguousarray(image, dtype=np.uint8)


def _summary(episode: Episode) -> str:
    total = episode.n_agents * episode.n_targets
    end = "all done" if episode.terminated else "horizon"
    return (
        f"{episode.config.name}: seed {episode.seed}, problem {episode.problem} \N{EM DASH} "
        f"{episode.targets_reached}/{total} targets, {episode.collisions} collisions, "
        f"{episode.n_steps} steps ({end})"
    )


def _agent_handles(episode: Episode) -> list[Line2D]:
    handles = []
    for a in range(episode.n_agents):
        label = f"agent {a}  (r {episode.agent_radius[a]:.2f} m, v {episode.agent_speed[a]:.2f} m/step)"
        if episode.n_agents > 1:
            label += "  order " + "\N{RIGHTWARDS ARROW}".join(str(int(m)) for m in episode.agent_targets[a])
        handles.append(Line2D([], [], color=agent_color(a), linewidth=2, label=label))
    handles.append(
        Line2D(
            [],
            [],
            marker="s",
            markerfacecolor="#888888",
            markeredgecolor="white",
            linestyle="none",
            label="start",
        )
    )
    handles.append(
        Line2D(
            [],
            [],
            marker="o",
            markersize=9,
            markerfacecolor=(0.11, 0.13, 0.15, 0.45),
            markeredgecolor=OBSTACLE_COLOR,
            linestyle="none",
            label="obstacle (keep-out)",
        )
    )
    handles.append(
        Line2D(
            [],
            [],
            marker="o",
            markersize=9,
            markerfacecolor=TARGET_FILL,
            markeredgecolor=TARGET_COLOR,
            linestyle="none",
            label="target (visiting order)" if episode.n_agents == 1 else "target (index)",
        )
    )
    return handles


def plot_episode(episode: Episode, path: str | os.PathLike[str], dpi: int = 120) -> None:
    """Write a Figure-1-style picture of a whole episode to ``path``, atomically.

    The field, every agent's full trajectory from its start marker to its final
    position, the targets numbered in visiting order (one agent) or by index (several),
    the obstacles at the end with the paths of chasing ones, a legend and a title with
    domain, seed, problem, targets reached and collisions. The format follows the
    suffix (PNG for ``.png``).

    :raises ValueError: matplotlib does not know the suffix's format
    """
    path = os.fspath(path)
    config = episode.config
    fig = Figure(figsize=(9.0, 7.0), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw_field(ax, config)
    draw_scene(ax, episode, episode.n_steps, trails=True, start_markers=True, fade_reached=False)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_xticks(np.arange(0, config.field.length + 1e-9, 1.0))
    ax.set_yticks(np.arange(0, config.field.width + 1e-9, 1.0))
    ax.set_title(_summary(episode), fontsize=11)
    fig.legend(
        handles=_agent_handles(episode),
        loc="outside lower center",
        ncol=2 if episode.n_agents > 1 else 4,
        fontsize=8,
        frameon=False,
    )
    suffix = os.path.splitext(path)[1].lstrip(".").lower() or "png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=suffix, bbox_inches="tight", pad_inches=0.15)


def frame_steps(n_steps: int, max_frames: int | None) -> np.ndarray:
    """The steps an animation shows: all of ``0..n_steps``, or ``max_frames`` of them
    evenly spaced, always including the first and the last."""
    if max_frames is None or max_frames >= n_steps + 1:
        return np.arange(n_steps + 1)
    if max_frames < 2:
        raise ValueError(f"max_frames must be at least 2, got {max_frames}")
    return np.unique(np.round(np.linspace(0, n_steps, max_frames)).astype(int))


def _blend(color: str | tuple[float, ...], alpha: float, background: str) -> tuple[int, int, int]:
    """``color`` at ``alpha`` over ``background`` as 8-bit RGB."""
    fg, bg = np.array(to_rgb(color)), np.array(to_rgb(background))
    return tuple(int(round(255 * v)) for v in alpha * fg + (1 - alpha) * bg)  # type: ignore[return-value]


def _key_colors(episode: Episode) -> list[tuple[int, int, int]]:
    """Colours an animation needs exactly even if its first frame lacks them."""
    colors = [_blend(COLLISION_COLOR, 1.0, PITCH_COLOR)]
    for a in range(min(episode.n_agents, 8)):
        c = agent_color(a)
        colors += [_blend(c, 1.0, PITCH_COLOR), _blend(c, 0.35, PITCH_COLOR), _blend(c, 0.45, PITCH_COLOR)]
    colors.append(_blend(TARGET_FILL_FADED[:3], TARGET_FILL_FADED[3], PITCH_COLOR))
    return colors


class _CanvasPillowWriter(PillowWriter):
    """A :class:`PillowWriter` that grabs the canvas the animation has just drawn.

    matplotlib's writer redraws the whole figure with ``savefig`` for every frame after
    the animation has drawn it already; this one reads the Agg buffer (drawing only if
    the figure is stale) and maps every frame onto one palette, taken from the first
    frame plus ``key_colors`` (a collision edge, faded agents: colours that appear
    later). One palette keeps the GIF encoder fast and the file small, since unchanged
    regions compress away between frames.
    """

    def __init__(self, fps: int, key_colors: Sequence[tuple[int, int, int]] = ()) -> None:
        super().__init__(fps=fps)
        self._key_colors = list(key_colors)[:32]
        self._palette: Image.Image | None = None

    def grab_frame(self, **savefig_kwargs: object) -> None:
        canvas = self.fig.canvas
        if self.fig.stale:
            canvas.draw()
        rgb = np.ascontiguousarray(np.asarray(canvas.buffer_rgba())[..., :3])
        image = Image.fromarray(rgb)
        if self._palette is None:
            n = 256 - len(self._key_colors)
            first = image.quantize(n, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
            entries = (first.getpalette() or [])[: 3 * n]
            entries += [0] * (3 * n - len(entries))
            for color in self._key_colors:
                entries += list(color)
            self._palette = Image.new("P", (1, 1))
            self._palette.putpalette(entries)
        self._frames.append(image.quantize(palette=self._palette, dither=Image.Dither.NONE))


def animate_episode(
    episode: Episode,
    path: str | os.PathLike[str],
    fps: int = 10,
    max_frames: int | None = None,
    dpi: int = 80,
) -> int:
    """Write a GIF animation of ``episode`` to ``path``, atomically; returns the frame count.

    Frames show steps ``0..T`` (one step is 0.1 s, so ``fps=10`` is real time). With
    ``max_frames`` the episode is subsampled to at most that many evenly spaced steps
    (first and last always included), which plays faster than real time and renders
    proportionally faster; the default ``None`` keeps every step (a full 200-step
    episode takes about 10 s on two CPU cores). The scene's artists are created once and
    moved for each frame; every frame is mapped onto one shared palette.

    :param fps: frames per second of the GIF (at least 1)
    :param max_frames: at most this many frames (at least 2), or ``None`` for all
    :param dpi: resolution; the frame is 7.2 x 5.2 inches (576 x 416 pixels at 80 dpi)
    :raises ValueError: ``fps`` or ``max_frames`` out of range
    """
    if fps < 1:
        raise ValueError(f"fps must be at least 1, got {fps}")
    steps = frame_steps(episode.n_steps, max_frames)
    fig = Figure(figsize=(7.2, 5.2), dpi=dpi, facecolor=RUNOFF_COLOR)
    FigureCanvasAgg(fig)
    ax = _field_axes(fig, episode.config, rect=(0.0, 0.0, 1.0, 0.93))
    fig.text(0.5, 0.965, _summary(episode), ha="center", va="center", fontsize=9, color="white")
    scene = SceneArtists.for_episode(ax, episode, trails=True, start_markers=True)

    def show(step: int) -> list[Artist]:
        return scene.show_episode_step(episode, int(step), info=True)

    animation = FuncAnimation(fig, show, frames=list(steps), init_func=lambda: [], blit=False, repeat=False)
    with atomic_path(path) as tmp:
        animation.save(tmp, writer=_CanvasPillowWriter(fps, _key_colors(episode)), dpi=dpi)
    return len(steps)
