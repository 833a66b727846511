"""Validated configurations of the policy network and of training.

``ModelConfig.preset("paper")`` has DARE's sizes (REFERENCE.md B); ``"cpu"`` is a small model that
trains on a 2-core machine. Both serialise to plain JSON (``to_dict`` / ``from_dict``), which is what
a checkpoint stores next to its weights.

Example::

    >>> cfg = ModelConfig.preset("cpu")
    >>> cfg.null_planner_id
    8
    >>> ModelConfig.from_dict(cfg.to_dict()) == cfg
    True
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from .constants import ACTION_DIM, MAX_PLANNERS, NODE_FEATURES, NUM_OFFSETS, OBS_HORIZON, PRED_HORIZON

#: Planner classes in the order of their ids (REFERENCE.md A); the null id is ``len(PLANNERS)``.
PLANNERS: tuple[str, ...] = (
    "nearest",
    "info_gain",
    "directional_+x",
    "directional_-x",
    "directional_+y",
    "directional_-y",
    "tare",
    "ground_truth",
)


class ConfigError(ValueError):
    """A configuration value is out of range or inconsistent; the message quotes it."""


def _check(ok: bool, message: str) -> None:
    if not ok:
        raise ConfigError(message)


def _positive_int(name: str, value: Any, maximum: int | None = None) -> None:
    _check(
        isinstance(value, int) and not isinstance(value, bool) and value > 0,
        f"{name} must be a positive integer, got {value!r}",
    )
    _check(maximum is None or value <= maximum, f"{name} must be at most {maximum}, got {value!r}")


#: Upper bounds of the model's sizes (far above the paper's, low enough that a bad config file
#: cannot make building the network allocate without bound).
SIZE_LIMITS = {
    "node_features": 64,
    "encoder_dim": 8192,
    "encoder_layers": 64,
    "encoder_heads": 256,
    "encoder_ff": 65536,
    "max_degree": 1024,
    "model_dim": 8192,
    "denoiser_layers": 64,
    "denoiser_heads": 256,
    "denoiser_ff": 65536,
    "obs_horizon": 64,
    "pred_horizon": 64,
    "action_dim": 64,
}


def planner_list(value: Any, what: str = "planners") -> tuple[str, ...]:
    """``value`` (a list or tuple of planner names) as a tuple; a string (``"nearest"``, which
    would be seven one-letter planners) or any other value is a :class:`ConfigError` naming
    ``what``."""
    _check(
        isinstance(value, list | tuple) and all(isinstance(p, str) and p for p in value),
        f"{what} must be a list of planner names, got {value!r}"
        + (f" (a string; did you mean [{value!r}]?)" if isinstance(value, str) else ""),
    )
    return tuple(value)


def _fraction(name: str, value: Any, *, closed_top: bool = False) -> None:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    ok = ok and 0.0 <= value and (value <= 1.0 if closed_top else value < 1.0)
    top = "1]" if closed_top else "1)"
    _check(ok, f"{name} must be a number in [0, {top}, got {value!r}")


PREDICTIONS = ("epsilon", "sample")
"""What the denoiser predicts: the noise (DARE's choice) or the clean actions (see pcdp.diffusion)."""

ENCODER_MIXING = ("attention", "mean")
"""How encoder nodes combine their graph neighbours: DARE's neighbour attention, or message passing
by the neighbour mean (a constant sparse matrix product, about 17x cheaper per layer on CPU)."""

CPU_SCHEDULE_PRESETS = ("cpu", "wide", "wide-encoder")
"""Training presets that share the ``cpu`` schedule (:meth:`TrainConfig.preset`)."""


@dataclass(frozen=True)
class ModelConfig:
    """Sizes of the graph encoder and the denoiser, horizons, and the planner vocabulary.

    ``position_octaves``: node positions also enter the encoder as sines and cosines at this many
    wavelengths (16 m, 32 m, ...), so a small network can tell its neighbours' offsets apart (0:
    DARE's raw features only).

    ``prediction``: what the denoiser predicts, ``"epsilon"`` (the noise, DARE's) or ``"sample"``
    (the clean actions); see :mod:`pcdp.diffusion`. ``action_head``: an auxiliary classifier of the
    8 actions from the latents and planner embedding, trained with cross-entropy beside the
    diffusion loss (``TrainConfig.action_head_weight``) so the encoder learns what the actions
    depend on in hundreds of steps rather than through the denoiser alone; sampling never uses it.
    On this machine's one-hour budget an ``epsilon`` model without the head did not learn to use
    the observation (sampled current-action accuracy 16% for ``nearest`` after 8000 steps);
    ``sample`` with the head learns it (figures in ``experiments/planner_behaviour.py``).

    ``planner_pooling``: the planner embedding also biases the query of the encoder's pooling
    cross-attention, so each planner id reads its own latent from the same node states (the
    planner picks *which* frontier matters, not only how to move). Without it the latent is
    planner-agnostic and only the denoiser sees the planner, as REFERENCE.md A states it; the
    ``cpu`` preset turns it on (see ``experiments/planner_behaviour.py`` for the effect).
    """

    node_features: int = NODE_FEATURES
    encoder_dim: int = 256
    encoder_layers: int = 6
    encoder_heads: int = 4
    encoder_ff: int = 512
    encoder_mixing: str = "attention"
    position_octaves: int = 0
    max_degree: int = NUM_OFFSETS
    model_dim: int = 256
    denoiser_layers: int = 8
    denoiser_heads: int = 4
    denoiser_ff: int = 1024
    dropout: float = 0.3
    obs_horizon: int = OBS_HORIZON
    pred_horizon: int = PRED_HORIZON
    action_dim: int = ACTION_DIM
    condition_on_planner: bool = True
    planner_pooling: bool = False
    prediction: str = "epsilon"
    action_head: bool = False
    planners: tuple[str, ...] = PLANNERS

    def __post_init__(self) -> None:
        for name, maximum in SIZE_LIMITS.items():
            _positive_int(name, getattr(self, name), maximum)
        _check(
            self.encoder_dim % self.encoder_heads == 0,
            f"encoder_dim {self.encoder_dim} is not divisible by encoder_heads {self.encoder_heads}",
        )
        _check(
            self.model_dim % self.denoiser_heads == 0,
            f"model_dim {self.model_dim} is not divisible by denoiser_heads {self.denoiser_heads}",
        )
        _check(
            self.encoder_mixing in ENCODER_MIXING,
            f"encoder_mixing must be one of {list(ENCODER_MIXING)}, got {self.encoder_mixing!r}",
        )
        _fraction("dropout", self.dropout)
        _check(
            self.obs_horizon == OBS_HORIZON,
            f"obs_horizon must be {OBS_HORIZON} (T_o of the paper), got {self.obs_horizon!r}",
        )
        _check(
            self.action_dim == ACTION_DIM,
            f"action_dim must be {ACTION_DIM} (two 5-way one-hots), got {self.action_dim!r}",
        )
        _check(
            isinstance(self.condition_on_planner, bool),
            f"condition_on_planner must be a bool, got {self.condition_on_planner!r}",
        )
        _check(
            isinstance(self.position_octaves, int)
            and not isinstance(self.position_octaves, bool)
            and 0 <= self.position_octaves <= 16,
            f"position_octaves must be an integer in 0..=16, got {self.position_octaves!r}",
        )
        _check(
            self.prediction in PREDICTIONS,
            f"prediction must be one of {list(PREDICTIONS)}, got {self.prediction!r}",
        )
        _check(isinstance(self.action_head, bool), f"action_head must be a bool, got {self.action_head!r}")
        _check(
            isinstance(self.planner_pooling, bool),
            f"planner_pooling must be a bool, got {self.planner_pooling!r}",
        )
        _check(
            self.condition_on_planner or not self.planner_pooling,
            "planner_pooling needs condition_on_planner (the pooling query is biased by the planner)",
        )
        _check(
            isinstance(self.planners, list | tuple) and 0 < len(self.planners) <= MAX_PLANNERS,
            f"planners must be a list of 1 to {MAX_PLANNERS} names, got {self.planners!r}",
        )
        planners = tuple(self.planners)
        _check(
            all(isinstance(p, str) and p for p in planners),
            f"planners must be a non-empty list of names, got {self.planners!r}",
        )
        _check(len(set(planners)) == len(planners), f"planners has duplicates: {self.planners!r}")
        object.__setattr__(self, "planners", planners)

    @property
    def num_planners(self) -> int:
        """The number of planner classes (the null id is this number)."""
        return len(self.planners)

    @property
    def null_planner_id(self) -> int:
        """The id of the null (planner-agnostic) condition: one past the last planner."""
        return len(self.planners)

    @classmethod
    def preset(cls, name: str, **overrides: Any) -> ModelConfig:
        """``"paper"``: DARE's architecture and sizes (about 12.5 M parameters, epsilon prediction).
        ``"cpu"``: small and fast on 2 cores (about 0.3 M): neighbour-mean encoder with Fourier
        positions, planner-biased pooling, clean-action prediction and the auxiliary action head,
        which is what lets it learn planner-specific behaviour within an hour on this machine.
        ``"wide"``: the ``cpu`` encoder with a denoiser four times its size (model width 128, 4
        layers, FF 512; about 1.5 M parameters) at about the ``cpu`` preset's training speed (the
        encoder costs it) and twice its decision time, to test whether capacity limits the
        imitation of eight styles.
        ``"wide-encoder"``: the ``cpu`` denoiser with a wider and deeper encoder (width 64, FF 128,
        3 layers: three hops of graph neighbours instead of two), to test whether what the network sees
        of the graph limits the imitation.
        ``"tiny"``: the ``cpu`` structure at a fraction of its size (about 0.06 M), for tests and
        smoke runs."""
        cpu = dict(
            encoder_dim=32,
            encoder_layers=2,
            encoder_mixing="mean",
            encoder_heads=4,
            encoder_ff=64,
            model_dim=64,
            denoiser_layers=3,
            denoiser_heads=4,
            denoiser_ff=256,
            dropout=0.1,
            planner_pooling=True,
            position_octaves=6,
            prediction="sample",
            action_head=True,
        )
        tiny = dict(
            encoder_dim=16, encoder_ff=32, model_dim=32, denoiser_layers=2, denoiser_ff=64, dropout=0.0
        )
        wide = dict(model_dim=128, denoiser_layers=4, denoiser_ff=512)
        wide_encoder = dict(encoder_dim=64, encoder_ff=128, encoder_layers=3)
        presets = {
            "paper": {},
            "cpu": cpu,
            "wide": {**cpu, **wide},
            "wide-encoder": {**cpu, **wide_encoder},
            "tiny": {**cpu, **tiny},
        }
        if name not in presets:
            raise ConfigError(f"unknown model preset {name!r}; expected one of {sorted(presets)}")
        settings = {**presets[name], **overrides}
        if not settings.get("condition_on_planner", True) and "planner_pooling" not in overrides:
            settings["planner_pooling"] = False  # the DARE baseline of a preset has no planner at all
        return cls(**settings)

    def to_dict(self) -> dict[str, Any]:
        """The config as plain JSON-ready values (what a checkpoint stores)."""
        d = dataclasses.asdict(self)
        d["planners"] = list(self.planners)
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ModelConfig:
        """The config of :meth:`to_dict`'s output; unknown fields are an error."""
        if not isinstance(data, dict):
            raise ConfigError(f"a ModelConfig must be a JSON object, got {type(data).__name__}")
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(f"unknown ModelConfig fields {unknown!r}")
        data = dict(data)
        if "planners" in data:
            data["planners"] = tuple(data["planners"])
        return cls(**data)

    def differences(self, other: ModelConfig) -> dict[str, tuple[Any, Any]]:
        """Fields whose values differ, as ``{name: (self_value, other_value)}``."""
        a, b = self.to_dict(), other.to_dict()
        return {k: (a[k], b[k]) for k in a if a[k] != b[k]}


@dataclass(frozen=True)
class TrainConfig:
    """Optimiser, schedule, EMA and planner dropout (REFERENCE.md B "Training")."""

    lr: float = 1e-4
    betas: tuple[float, float] = (0.9, 0.95)
    weight_decay: float = 1e-3
    warmup_steps: int = 2000
    steps: int = 100_000
    batch_size: int = 128
    ema_decay: float = 0.9999
    ema_warmup_power: float = 0.75
    planner_dropout: float = 0.1
    action_head_weight: float = 1.0
    grad_clip: float = 1.0
    seed: int = 0
    val_every: int = 1000
    checkpoint_every: int = 1000
    val_batches: int = 4

    def __post_init__(self) -> None:
        _check(isinstance(self.lr, int | float) and self.lr > 0, f"lr must be positive, got {self.lr!r}")
        betas = tuple(self.betas)
        _check(
            len(betas) == 2 and all(0.0 <= b < 1.0 for b in betas),
            f"betas must be two numbers in [0, 1), got {self.betas!r}",
        )
        object.__setattr__(self, "betas", betas)
        _check(self.weight_decay >= 0, f"weight_decay must be >= 0, got {self.weight_decay!r}")
        _check(
            isinstance(self.warmup_steps, int) and self.warmup_steps >= 0,
            f"warmup_steps must be an integer >= 0, got {self.warmup_steps!r}",
        )
        for name in ("steps", "batch_size", "val_every", "checkpoint_every", "val_batches"):
            _positive_int(name, getattr(self, name))
        _check(
            self.warmup_steps < self.steps,
            f"warmup_steps {self.warmup_steps!r} must be below steps {self.steps!r}",
        )
        _fraction("ema_decay", self.ema_decay)
        _check(self.ema_warmup_power > 0, f"ema_warmup_power must be positive, got {self.ema_warmup_power!r}")
        _fraction("planner_dropout", self.planner_dropout, closed_top=True)
        _check(
            self.action_head_weight >= 0,
            f"action_head_weight must be >= 0, got {self.action_head_weight!r}",
        )
        _check(self.grad_clip > 0, f"grad_clip must be positive, got {self.grad_clip!r}")
        _check(
            isinstance(self.seed, int) and self.seed >= 0, f"seed must be an integer >= 0, got {self.seed!r}"
        )

    @classmethod
    def preset(cls, name: str, **overrides: Any) -> TrainConfig:
        """``"paper"``: DARE's schedule (a run shorter than 40,000 steps warms up for 5% of them).
        ``"cpu"`` (and ``"wide"`` and ``"wide-encoder"``, the same schedule): same optimiser, warm-up
        scaled to a short run (``warmup_steps = 5%`` of ``steps`` unless given) and a higher learning
        rate."""
        if name == "paper":
            steps = overrides.get("steps", cls.steps)
            return cls(**{"warmup_steps": min(cls.warmup_steps, max(1, steps // 20)), **overrides})
        if name in CPU_SCHEDULE_PRESETS:
            steps = overrides.get("steps", 10_000)
            base = dict(
                lr=1e-3,
                steps=steps,
                warmup_steps=max(1, steps // 20),
                ema_decay=0.999,
                val_every=max(1, min(500, steps // 10)),
                checkpoint_every=max(1, min(500, steps // 10)),
            )
            return cls(**{**base, **overrides})
        raise ConfigError(
            f"unknown training preset {name!r}; expected one of {['paper', *CPU_SCHEDULE_PRESETS]}"
        )

    def to_dict(self) -> dict[str, Any]:
        """The config as plain JSON-ready values (saved with a training run)."""
        d = dataclasses.asdict(self)
        d["betas"] = list(self.betas)
        return d
