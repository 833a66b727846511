"""The table's diffusion methods by name (:data:`DIFFUSION_METHODS`), the models they use
(:data:`MODELS`) and the classical rows (see :mod:`pcdp.methods`)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .._core import PlannerName, ScoreName, SelectorName
#: The models a diffusion method can use, with their shipped files (in ``models/``).
MODELS = {
    "pcdp": "pcdp-cpu.safetensors",
    "dare": "dare-cpu.safetensors",
    "dare8k": "dare8k-cpu.safetensors",
    # pcdp-cpu fine-tuned on 4-agent team demonstrations (models/README.md).
    "pcdpteam": "pcdp-team-cpu.safetensors",
    # DAgger (pcdp.dagger): dare-cpu fine-tuned on ground-truth take-overs of its own
    # closed-loop episodes (models/README.md).
    "daredagger": "dare-dagger-cpu.safetensors",
}


def model_path(model: str) -> Path:
    """The shipped file of ``model``: in ``$PCDP_MODELS`` if set, else in the repository's
    ``models/`` (an editable install), else in ``./models``."""
    if folder := os.environ.get("PCDP_MODELS"):
        return Path(folder) / MODELS[model]
    repo = Path(__file__).resolve().parents[3] / "models"
    return (repo if repo.is_dir() else Path.cwd() / "models") / MODELS[model]


@dataclass(frozen=True)
class DiffusionMethod:
    """How one table row proposes and selects candidates."""

    model: str
    proposer: str
    selector: SelectorName
    score: ScoreName
    #: Candidates per agent; with proposer ``planner`` a multiple of the model's planner ids
    #: (that many per id).
    k: int = 8
    paper: bool = False
    #: Weight per metre of travel, if not the score's own (paper 0.02, frontier_gain 0.1).
    travel: float | None = None
    #: A classical planner whose plan (rolled out on a copy of the episode) is offered to each
    #: agent beside the K candidates.
    extra: PlannerName | None = None
    #: Classifier-free guidance scale of the planner ids (proposer ``planner`` only; None: plain
    #: conditioning, :meth:`pcdp.policy.Policy.sample_actions`).
    guidance: float | None = None

    def describe(self) -> str:
        """One line: model, proposer x K (and its guidance scale if set), selector, score (and a
        travel weight if set)."""
        travel = "" if self.travel is None else f", travel weight {self.travel}"
        extra = "" if self.extra is None else f" + {self.extra}'s plan (its state kept across decisions)"
        guided = "" if self.guidance is None else f" at guidance {self.guidance:g}"
        proposer = f"{self.proposer} x{self.k}{guided}{extra}"
        return f"{self.model} model, {proposer}, {self.selector}, {self.score} score{travel}"


#: Every diffusion method by name (the paper's rows are marked ``paper=True``).
DIFFUSION_METHODS: dict[str, DiffusionMethod] = {
    "dare-independent": DiffusionMethod("dare", "sample", "independent", "paper", k=1, paper=True),
    "dare-rerank": DiffusionMethod("dare", "sample", "exhaustive", "paper", paper=True),
    "dare8k-rerank": DiffusionMethod("dare8k", "sample", "exhaustive", "paper", paper=True),
    "pcdp-independent": DiffusionMethod("pcdp", "planner", "independent", "paper", paper=True),
    "pcdp-rerank": DiffusionMethod("pcdp", "planner", "exhaustive", "paper", paper=True),
    "pcdp-null-rerank": DiffusionMethod("pcdp", "null", "exhaustive", "paper"),
    # The paper's row with classifier-free guidance of the planner ids: halfway to the null id,
    # and twice the id's pull.
    "pcdp-cfg05-rerank": DiffusionMethod("pcdp", "planner", "exhaustive", "paper", guidance=0.5),
    "pcdp-cfg2-rerank": DiffusionMethod("pcdp", "planner", "exhaustive", "paper", guidance=2.0),
    # Stronger pulls, for choosing the scale on the validation maps (models/README.md).
    "pcdp-cfg3-rerank": DiffusionMethod("pcdp", "planner", "exhaustive", "paper", guidance=3.0),
    "pcdp-cfg4-rerank": DiffusionMethod("pcdp", "planner", "exhaustive", "paper", guidance=4.0),
    "pcdp-gain": DiffusionMethod("pcdp", "planner", "exhaustive", "frontier_gain"),
    "pcdp-null-gain": DiffusionMethod("pcdp", "null", "exhaustive", "frontier_gain"),
    "dare-gain": DiffusionMethod("dare", "sample", "exhaustive", "frontier_gain"),
    "dare8k-gain": DiffusionMethod("dare8k", "sample", "exhaustive", "frontier_gain"),
    "pcdp-tour": DiffusionMethod("pcdp", "planner", "independent", "coverage_tour"),
    "dare-tour": DiffusionMethod("dare", "sample", "independent", "coverage_tour"),
    "pcdp-gain-tare": DiffusionMethod("pcdp", "planner", "exhaustive", "frontier_gain", extra="tare"),
    "dare-gain-tare": DiffusionMethod("dare", "sample", "exhaustive", "frontier_gain", extra="tare"),
    "pcdpteam-gain-tare": DiffusionMethod("pcdpteam", "planner", "exhaustive", "frontier_gain", extra="tare"),
    "pcdpteam-tour-tare": DiffusionMethod(
        "pcdpteam", "planner", "independent", "coverage_tour", extra="tare"
    ),
    "pcdpteam-teamtour-tare": DiffusionMethod(
        "pcdpteam", "planner", "independent", "team_tour", extra="tare"
    ),
    "dare-teamtour-tare": DiffusionMethod("dare", "sample", "independent", "team_tour", extra="tare"),
    "pcdpteam2-teamtour-tare": DiffusionMethod(
        "pcdpteam", "planner", "independent", "team_tour", k=16, extra="tare"
    ),
    "pcdpteam3-teamtour-tare": DiffusionMethod(
        "pcdpteam", "planner", "independent", "team_tour", k=24, extra="tare"
    ),
    "daredagger-independent": DiffusionMethod("daredagger", "sample", "independent", "paper", k=1),
    "daredagger-rerank": DiffusionMethod("daredagger", "sample", "exhaustive", "paper"),
}

#: Classical methods of the paper's table (any name of ``pcdp._core.PLANNER_NAMES`` works).
CLASSICAL_METHODS = ("nearest", "nbvp", "tare", "ground_truth")
