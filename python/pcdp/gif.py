"""Pictures of a run: one GIF frame per decision step (Pillow).

Each frame shows the step number, the shared belief (unknown grey, free white, walls black), the
frontier points, every agent (a disc in its colour) with its trail, its candidates of this step (thin)
and the chosen one (thick).

Example::

    >>> from pcdp import _core
    >>> ep = _core.Episode(_core.Map.generate(40.0, seed=0), agents=2, seed=0)
    >>> rec = GifRecorder(scale=2)
    >>> rec.add(ep, ep.agent_cells)
    >>> len(rec.frames)
    1
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

from .actions import LATTICE_M

#: Agent colours (RGB), repeated for larger teams.
COLOURS = [(220, 50, 47), (38, 139, 210), (133, 153, 0), (211, 54, 130), (181, 137, 0), (42, 161, 152)]
#: Belief codes (0 unknown, 1 free, 2 occupied) as grey levels.
BELIEF_GREY = np.array([150, 255, 20], dtype=np.uint8)
#: Side of a map cell in metres (DARE's 0.4 m).
CELL_M = 0.4
_CELLS_PER_STEP = round(LATTICE_M / CELL_M)


def trajectory_cells(start: tuple[int, int], offsets) -> list[tuple[int, int]]:
    """The cells of the lattice nodes a trajectory of offsets ``[T, 2]`` visits from ``start``
    (``start`` first)."""
    x, y = start
    cells = [(x, y)]
    for di, dj in offsets:
        x, y = x + int(di) * _CELLS_PER_STEP, y + int(dj) * _CELLS_PER_STEP
        cells.append((x, y))
    return cells


class GifRecorder:
    """Collects frames of an episode; :meth:`save` writes them as an animated GIF."""

    def __init__(self, scale: int = 2, ms_per_frame: int = 120) -> None:
        if scale < 1:
            raise ValueError(f"scale must be at least 1, got {scale}")
        self.scale = scale
        self.ms_per_frame = ms_per_frame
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
            img = img.resize((img.width * self.scale, img.height * self.scale), Image.NEAREST)
        draw = ImageDraw.Draw(img)
        for f in episode.frontier_cells():
            x, y = self._xy(f)
            draw.point((x, y), fill=(255, 140, 0))
        now = list(episode.agent_cells)
        if not self.trails:
            self.trails = [[tuple(c)] for c in cells_before]
        for a, c in enumerate(now):
            if tuple(c) != self.trails[a][-1]:
                self.trails[a].append(tuple(c))
        r = max(2.0, 1.5 * self.scale)
        for a, before in enumerate(cells_before):
            colour = COLOURS[a % len(COLOURS)]
            if candidates is not None:
                for k, offsets in enumerate(candidates[a]):
                    path = [self._xy(c) for c in trajectory_cells(tuple(before), offsets)]
                    best = chosen is not None and k == chosen[a]
                    light = tuple(int(0.45 * v + 0.55 * 255) for v in colour)
                    draw.line(path, fill=colour if best else light, width=3 if best else 1)
            trail = [self._xy(c) for c in self.trails[a]]
            if len(trail) > 1:
                draw.line(trail, fill=colour, width=2)
            x, y = self._xy(now[a])
            draw.ellipse((x - r, y - r, x + r, y + r), fill=colour, outline=(0, 0, 0))
        # The step number (also keeps every frame distinct: GIF writers merge equal frames).
        draw.text((4, 2), f"step {episode.steps}", fill=(0, 0, 0))
        self.frames.append(img)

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
