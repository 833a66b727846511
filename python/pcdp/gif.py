"""Pictures of a run: one GIF frame per decision step (Pillow).

Each frame shows the shared belief (unknown grey, free white, walls black), the frontier points
(orange), every agent (a disc in its colour) with its trail, its candidates of this step (thin,
light) and the chosen one (thick). Beside the map a panel (``legend=True``, the default) gives the
step counter and the explored fraction, each agent's travel so far in metres, and the legend.

Example::

    >>> from pcdp import _core
    >>> ep = _core.Episode(_core.Map.generate(40.0, seed=0), agents=2, seed=0)
    >>> rec = GifRecorder(scale=2)
    >>> rec.add(ep, ep.agent_cells)
    >>> len(rec.frames), rec.frames[0].width == 2 * 100 + PANEL_PX
    (1, True)
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from .constants import CELL_SIZE_M, LATTICE_M

#: Agent colours (RGB), repeated for larger teams.
COLOURS = [(220, 50, 47), (38, 139, 210), (133, 153, 0), (211, 54, 130), (181, 137, 0), (42, 161, 152)]
#: Belief codes (0 unknown, 1 free, 2 occupied) as grey levels.
BELIEF_GREY = np.array([150, 255, 20], dtype=np.uint8)
#: Frontier points.
FRONTIER = (255, 140, 0)
_CELLS_PER_STEP = round(LATTICE_M / CELL_SIZE_M)

#: Width of the panel beside the map (pixels), its font size and line height.
PANEL_PX = 200
FONT_PX = 14
LINE_PX = 20
_PAD = 8
_PANEL_BG = (250, 250, 250)
_INK = (0, 0, 0)


@cache
def _font() -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """Pillow's bundled font (Aileron) at :data:`FONT_PX`."""
    return ImageFont.load_default(size=FONT_PX)


def _light(colour: tuple[int, int, int]) -> tuple[int, ...]:
    return tuple(int(0.45 * v + 0.55 * 255) for v in colour)


def trajectory_cells(start: tuple[int, int], offsets: np.ndarray) -> list[tuple[int, int]]:
    """The cells of the lattice nodes a trajectory of offsets ``[T, 2]`` visits from ``start``
    (``start`` first)."""
    x, y = start
    cells = [(x, y)]
    for di, dj in offsets:
        x, y = x + int(di) * _CELLS_PER_STEP, y + int(dj) * _CELLS_PER_STEP
        cells.append((x, y))
    return cells


def counter_box(agents: int) -> tuple[int, int, int, int]:
    """The panel's changing part in frame pixels relative to the panel's left edge: the step
    counter, the explored fraction and the ``agents`` lines of travel (``(x0, y0, x1, y1)``)."""
    return (0, 0, PANEL_PX, _PAD + (3 + agents) * LINE_PX)


def panel_height(agents: int) -> int:
    """Pixels the panel needs for a team of ``agents``: the counter, travel and legend lines."""
    return counter_box(agents)[3] + LINE_PX // 2 + 6 * LINE_PX + _PAD


def _swatch(draw: ImageDraw.ImageDraw, name: str, x: int, y: int) -> None:
    """The legend's sample of ``name``, 24 pixels wide from ``(x, y)`` (agent 1's colour)."""
    colour = COLOURS[0]
    if name == "candidates":
        draw.line((x, y, x + 24, y), fill=_light(colour), width=1)
    elif name == "chosen":
        draw.line((x, y, x + 24, y), fill=colour, width=3)
    elif name == "trail":
        draw.line((x, y, x + 24, y), fill=colour, width=2)
    elif name == "frontier":
        for i in range(6):
            draw.rectangle((x + 4 * i, y - 1, x + 4 * i + 1, y), fill=FRONTIER)
    else:  # the belief's three grey levels
        for i, code in enumerate((1, 0, 2)):
            grey = int(BELIEF_GREY[code])
            draw.rectangle((x + 9 * i, y - 4, x + 9 * i + 7, y + 4), fill=(grey,) * 3, outline=_INK)


class GifRecorder:
    """Collects frames of an episode; :meth:`save` writes them as an animated GIF. With
    ``legend`` (the default) each frame has the panel of :data:`PANEL_PX` pixels right of the map;
    without it a frame is the map alone (``scale`` pixels per cell)."""

    def __init__(self, scale: int = 2, ms_per_frame: int = 120, legend: bool = True) -> None:
        if scale < 1:
            raise ValueError(f"scale must be at least 1, got {scale}")
        self.scale = scale
        self.ms_per_frame = ms_per_frame
        self.legend = legend
        self.frames: list[Image.Image] = []
        self.trails: list[list[tuple[int, int]]] = []

    def _xy(self, cell: tuple[int, int]) -> tuple[float, float]:
        return ((cell[0] + 0.5) * self.scale, (cell[1] + 0.5) * self.scale)

    def add(
        self,
        episode: Any,
        cells_before: Sequence[tuple[int, int]],
        candidates: np.ndarray | None = None,
        chosen: Sequence[int] | None = None,
    ) -> None:
        """Adds the frame of one step: ``episode`` after the move, the agents' cells before it,
        and optionally their candidates ``[A, K, T, 2]`` (lattice offsets from the current node)
        and chosen indices."""
        grey = BELIEF_GREY[np.asarray(episode.belief())]
        img = Image.fromarray(grey, mode="L").convert("RGB")
        if self.scale > 1:
            img = img.resize((img.width * self.scale, img.height * self.scale), Image.Resampling.NEAREST)
        draw = ImageDraw.Draw(img)
        s = self.scale
        for i, j in episode.frontier_cells():  # each frontier cell filled
            draw.rectangle((i * s, j * s, i * s + s - 1, j * s + s - 1), fill=FRONTIER)
        now = list(episode.agent_cells)
        if not self.trails:
            self.trails = [[(i, j)] for i, j in cells_before]
        for a, (i, j) in enumerate(now):
            if (i, j) != self.trails[a][-1]:
                self.trails[a].append((i, j))
        r = max(2.0, 1.5 * self.scale)
        for a, before in enumerate(cells_before):
            colour = COLOURS[a % len(COLOURS)]
            if candidates is not None:
                for k, offsets in enumerate(candidates[a]):
                    path = [self._xy(c) for c in trajectory_cells(before, offsets)]
                    best = chosen is not None and k == chosen[a]
                    draw.line(path, fill=colour if best else _light(colour), width=3 if best else 1)
            trail = [self._xy(c) for c in self.trails[a]]
            if len(trail) > 1:
                draw.line(trail, fill=colour, width=2)
            x, y = self._xy(now[a])
            draw.ellipse((x - r, y - r, x + r, y + r), fill=colour, outline=_INK)
        if self.legend:
            img = self._with_panel(img, episode, len(now))
        else:  # the step number keeps every frame distinct (GIF writers merge equal frames)
            draw.text((4, 2), f"step {episode.steps}", fill=_INK)
        self.frames.append(img)

    def _with_panel(self, img: Image.Image, episode: Any, agents: int) -> Image.Image:
        """``img`` with the panel at its right: counter, travel so far, legend."""
        frame = Image.new("RGB", (img.width + PANEL_PX, max(img.height, panel_height(agents))), _PANEL_BG)
        frame.paste(img, (0, 0))
        draw = ImageDraw.Draw(frame)
        font = _font()
        x, y = img.width + _PAD, _PAD
        explored = episode.metrics()["explored_rate"]
        for text in (
            f"step {episode.steps} of at most {episode.max_steps}",
            f"explored {100 * explored:.0f}%",
        ):
            draw.text((x, y), text, fill=_INK, font=font)
            y += LINE_PX
        draw.text((x, y), "travel so far:", fill=_INK, font=font)
        y += LINE_PX
        for a, metres in enumerate(episode.travel_m):
            mid = y + LINE_PX // 2 - 2
            draw.ellipse((x + 2, mid - 5, x + 12, mid + 5), fill=COLOURS[a % len(COLOURS)], outline=_INK)
            draw.text((x + 20, y), f"agent {a + 1}: {metres:6.1f} m", fill=_INK, font=font)
            y += LINE_PX
        y = counter_box(agents)[3] + LINE_PX // 2
        draw.text((x, y), "legend:", fill=_INK, font=font)
        for name in ("candidates", "chosen", "trail", "frontier", "free / unknown / wall"):
            y += LINE_PX
            _swatch(draw, name, x, y + LINE_PX // 2 - 2)
            draw.text((x + 32, y), name, fill=_INK, font=font)
        return frame

    def save(self, path: str | os.PathLike) -> Path:
        """Writes the frames as a looping GIF (atomically); returns the path."""
        if not self.frames:
            raise ValueError(f"{path}: no frames to write")
        path = Path(path)
        tmp = path.with_name(path.name + ".partial")
        try:
            self.frames[0].save(
                tmp,
                format="GIF",
                save_all=True,
                append_images=self.frames[1:],
                duration=self.ms_per_frame,
                loop=0,
                optimize=False,
            )
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)
        return path
