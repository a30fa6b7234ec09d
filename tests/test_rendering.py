"""Episode recording, rendering and the ``render`` command."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import build_state
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image
from typer.testing import CliRunner

from sb3_robosoccer.cli.app import app
from sb3_robosoccer.sim.baselines import TargetToTargetPolicy
from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.episode import Episode, record_episode
from sb3_robosoccer.sim.world import World
from sb3_robosoccer.viz.rendering import (
    animate_episode,
    draw_field,
    draw_scene,
    frame_steps,
    plot_episode,
    render_rgb,
)

SEED, PROBLEM = 10, 0  # the baseline reaches all 3 targets of this simple problem, in 15 steps


@pytest.fixture(scope="module")
def simple_episode() -> Episode:
    return record_episode("simple", SEED, PROBLEM, TargetToTargetPolicy("simple"))


def test_record_episode_baseline_reaches_every_target(simple_episode: Episode) -> None:
    ep = simple_episode
    T = ep.n_steps
    assert ep.targets_reached == 3 and ep.terminated
    assert 0 < T < ep.config.horizon
    assert ep.agent_pos.shape == (T + 1, 1, 2)
    assert ep.obstacle_pos.shape == (T + 1, 10, 2)
    assert ep.progress.shape == (T + 1, 1) and ep.collided.shape == (T, 1) and ep.reached.shape == (T, 1)
    assert ep.collided.dtype == bool and ep.reached.dtype == bool
    assert ep.agent_radius.shape == (1,) and ep.obstacle_radius.shape == (10,)
    assert ep.target_pos.shape == (3, 2) and ep.agent_targets.shape == (1, 3)
    assert sorted(ep.agent_targets[0]) == [0, 1, 2]
    assert ep.reached.sum() == 3 and ep.reached[-1, 0]
    assert np.all(np.diff(ep.progress[:, 0]) == ep.reached[:, 0])
    assert ep.collisions == int(ep.collided.sum())
    start = World("simple").reset(SEED, [PROBLEM])
    np.testing.assert_array_equal(ep.agent_pos[0], start.agent_pos[0])
    np.testing.assert_array_equal(ep.obstacle_pos, np.broadcast_to(start.obstacle_pos, ep.obstacle_pos.shape))


def test_record_episode_default_policy_and_horizon() -> None:
    same = record_episode("simple", SEED, PROBLEM)
    assert same.n_steps == record_episode("simple", SEED, PROBLEM, TargetToTargetPolicy()).n_steps
    # Large: the baseline does not finish seed 10 problem 0 before the horizon.
    ep = record_episode("large", 10, 0)
    assert ep.n_steps == ep.config.horizon and not ep.terminated
    assert ep.agent_pos.shape == (201, 3, 2) and ep.agent_targets.shape == (3, 10)
    assert (ep.obstacle_chases >= 0).all()


def test_record_episode_rejects_negative_seed() -> None:
    with pytest.raises(ValueError):
        record_episode("simple", -1, 0)


def test_render_rgb_shape_dtype_and_content() -> None:
    world = World("dynamic")
    world.reset(10, [0, 1])
    trail = []
    for _ in range(5):
        trail.append(world.state.agent_pos.copy())
        world.step(TargetToTargetPolicy().act(world.state))
    agent_trail = np.stack(trail)[:, 1]
    image = render_rgb(world.config, world.state, index=1, agent_trail=agent_trail)
    assert image.shape == (480, 720, 3) and image.dtype == np.uint8
    assert image.std() > 10 and len(np.unique(image.reshape(-1, 3), axis=0)) > 20
    small = render_rgb(world.config, world.state, index=0, size=(300, 200))
    assert small.shape == (200, 300, 3)
    other = render_rgb(world.config, world.state, 0)
    assert not np.array_equal(other, render_rgb(world.config, world.state, 1))
    with pytest.raises(IndexError):
        render_rgb(world.config, world.state, index=2)
    with pytest.raises(ValueError):
        render_rgb(world.config, world.state, agent_trail=np.zeros((4, 2, 2)))


def _red_pixels(image: np.ndarray) -> int:
    r, g, b = (image[..., i].astype(int) for i in range(3))
    return int(((r > 200) & (g < 40) & (b < 40)).sum())


def test_render_rgb_marks_a_collision_in_red() -> None:
    config = load_domain("simple")
    clear = build_state([[2.0, 2.0]], [[7.0, 5.0]], obstacle_pos=[[4.0, 2.0]], obstacle_radius=[0.3])
    hit = build_state([[3.8, 2.0]], [[7.0, 5.0]], obstacle_pos=[[4.0, 2.0]], obstacle_radius=[0.3])
    assert _red_pixels(render_rgb(config, clear)) == 0
    assert _red_pixels(render_rgb(config, hit)) > 20


def test_draw_scene_checks_the_step(simple_episode: Episode) -> None:
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw_field(ax, simple_episode.config)
    draw_scene(ax, simple_episode, 0)
    draw_scene(ax, simple_episode, simple_episode.n_steps, trails=False)
    with pytest.raises(ValueError):
        draw_scene(ax, simple_episode, simple_episode.n_steps + 1)


def test_frame_steps() -> None:
    np.testing.assert_array_equal(frame_steps(5, None), np.arange(6))
    np.testing.assert_array_equal(frame_steps(5, 10), np.arange(6))
    steps = frame_steps(200, 50)
    assert len(steps) == 50 and steps[0] == 0 and steps[-1] == 200 and np.all(np.diff(steps) > 0)
    with pytest.raises(ValueError):
        frame_steps(200, 1)


def test_plot_and_animate_write_whole_files(simple_episode: Episode, tmp_path) -> None:
    png, gif = tmp_path / "ep.png", tmp_path / "sub" / "ep.gif"
    plot_episode(simple_episode, png)
    assert animate_episode(simple_episode, gif, fps=5, max_frames=8) == 8
    with Image.open(png) as im:
        assert im.format == "PNG" and im.width > 500
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.n_frames == 8
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == ["ep.gif", "ep.png"]


runner = CliRunner()


def _files(path) -> list[str]:
    return sorted(p.name for p in path.rglob("*"))


def test_cli_render_png_and_gif(tmp_path) -> None:
    png = tmp_path / "episode.png"
    args = [
        "--domain",
        "simple",
        "--policy",
        "baseline",
        "--problem-seed",
        str(SEED),
        "--problem",
        str(PROBLEM),
    ]
    result = runner.invoke(app, ["render", *args, "--out", str(png)])
    assert result.exit_code == 0, result.output
    assert "episode.png" in result.output and "3/3 targets reached" in result.output
    with Image.open(png) as im:
        assert im.format == "PNG" and im.size[0] > 500 and im.size[1] > 400

    gif = tmp_path / "episode.gif"
    args = ["render", "--domain", "simple", "--policy", "baseline", "--out", str(gif), "--fps", "20"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.n_frames > 1 and im.size == (576, 416)
    assert _files(tmp_path) == ["episode.gif", "episode.png"]


@pytest.mark.parametrize(
    "args",
    [
        ["--out", "{tmp}/episode.txt"],
        ["--out", "{tmp}/episode"],
        ["--domain", "nope", "--out", "{tmp}/episode.png"],
        ["--seed", "-1", "--out", "{tmp}/episode.png"],
        ["--problem", "-3", "--out", "{tmp}/episode.gif"],
        ["--seed", str(2**63), "--out", "{tmp}/episode.png"],
        ["--problem-seed", str(2**63), "--out", "{tmp}/episode.png"],
        ["--problem-seed", "3", "--seed", "4", "--out", "{tmp}/episode.png"],
        ["--problem", str(2**63), "--out", "{tmp}/episode.png"],
        ["--policy", "magic", "--out", "{tmp}/episode.png"],
    ],
)
def test_cli_render_errors(tmp_path, args: list[str]) -> None:
    result = runner.invoke(app, ["render", *(a.format(tmp=tmp_path) for a in args)])
    assert result.exit_code != 0
    assert "error" in result.output.lower()
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert _files(tmp_path) == []


def test_cli_render_out_naming_a_folder_says_so(tmp_path) -> None:
    folder = tmp_path / "frames.png"
    folder.mkdir()
    result = runner.invoke(app, ["render", "--out", str(folder)])
    assert result.exit_code == 2
    assert result.output.strip() == (
        f"error: --out: {folder} is a folder: name a file in it, ending in .png (plot) or .gif (animation)"
    )


def test_cli_render_old_seed_spelling_still_works(tmp_path) -> None:
    new = runner.invoke(
        app, ["render", "--policy", "baseline", "--problem-seed", "11", "--out", str(tmp_path / "a.png")]
    )
    old = runner.invoke(
        app, ["render", "--policy", "baseline", "--seed", "11", "--out", str(tmp_path / "b.png")]
    )
    assert new.exit_code == old.exit_code == 0, old.output
    assert "is now --problem-seed" in old.output and "large seed 11 problem 0" in old.output
    assert new.output.splitlines()[-1].split(":", 1)[1] == old.output.splitlines()[-1].split(":", 1)[1]
