"""The GIF of a run (``make run``'s ``pcdp_run.gif``): one frame per step, and beside the map a
panel with the step counter, each agent's travel so far and the legend."""

import numpy as np
import pytest
from PIL import Image

from pcdp.gif import COLOURS, PANEL_PX, GifRecorder, counter_box, panel_height

core = pytest.importorskip("pcdp._core")


def _record(steps: int, agents: int = 3, **options) -> tuple[GifRecorder, object]:
    episode = core.Episode(core.Map.generate(45.0, 1), agents=agents, seed=0, max_steps=steps)
    rec = GifRecorder(scale=2, **options)
    rng = np.random.default_rng(0)
    while not episode.finished:
        before = episode.agent_cells
        episode.step_planner("nearest")
        rec.add(episode, before, rng.integers(-1, 2, size=(agents, 4, 7, 2)), [1] * agents)
    return rec, episode


def _frames(path) -> list[np.ndarray]:
    with Image.open(path) as im:
        frames = []
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB")))
    return frames


def test_every_frame_has_a_panel_whose_counter_changes_and_whose_legend_does_not(tmp_path):
    rec, episode = _record(steps=6)
    frames = _frames(rec.save(tmp_path / "run.gif"))
    assert len(frames) == episode.steps == 6
    h, w = episode.belief().shape
    assert frames[0].shape == (max(2 * h, panel_height(3)), 2 * w + PANEL_PX, 3)
    x0, y0, x1, y1 = counter_box(3)
    counter = [f[y0:y1, 2 * w + x0 : 2 * w + x1] for f in frames]
    legend = [f[y1 : panel_height(3), 2 * w :] for f in frames]
    for a, b in zip(counter, counter[1:], strict=False):
        assert (a != b).any(), "the step counter is the same in two frames"
    assert all((leg == legend[0]).all() for leg in legend), "the legend changed between frames"
    assert (legend[0] < 128).any(), "the legend has no text"


def test_the_panel_shows_each_agents_colour_and_the_map_is_unchanged_by_it():
    rec, episode = _record(steps=2, agents=3)
    plain, _ = _record(steps=2, agents=3, legend=False)
    h, w = episode.belief().shape
    frame, bare = np.asarray(rec.frames[-1]), np.asarray(plain.frames[-1])
    assert bare.shape == (2 * h, 2 * w, 3)
    # The map part is the bare picture, save the bare one's own step number in its corner.
    assert (frame[20 : 2 * h, : 2 * w] == bare[20:]).all()
    y1 = counter_box(3)[3]
    travel_lines = frame[:y1, 2 * w :].reshape(-1, 3)
    for colour in COLOURS[:3]:
        assert (travel_lines == colour).all(axis=1).any(), f"agent colour {colour} not in the panel"


def test_a_panel_taller_than_the_map_extends_the_frame():
    rec, episode = _record(steps=1, agents=8)
    h, _ = episode.belief().shape
    assert 2 * h < panel_height(8) == rec.frames[0].height
