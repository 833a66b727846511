"""How a model's sampled current moves relate to its demonstrator's, on held-out windows.

    python experiments/sample_spread.py CKPT DEMOS ground_truth|all

On 256 held-out windows of the first 2 demonstration files, 8 DDIM-10 samples each: how often a
sample is the demonstrator's move, how often one of the 8 is, how often a sample stays, how many
distinct current moves the 8 hold, and the auxiliary action head's argmax accuracy.
"""

import sys

import numpy as np
import torch

from pcdp import _core
from pcdp.actions import decode_actions
from pcdp.checkpoint import load_checkpoint
from pcdp.constants import CURRENT_STEP
from pcdp.policy import Policy
from pcdp.training.data import Batch

K = 8


def sample_spread(ckpt: str, demos: str, planners: str) -> None:
    """Prints the shares above for checkpoint ``ckpt`` on the windows of ``demos``."""
    torch.set_num_threads(1)
    net, extra = load_checkpoint(ckpt)
    net.eval()
    files = [str(f) for f in _core.demo_files(demos)][:2]
    names = None if planners == "all" else [planners]
    ds = _core.Dataset(demos, planners=names, files=files, holdout_every=20, holdout=True)
    b = Batch.from_numpy(ds.batch(np.linspace(0, len(ds) - 1, 256).round().astype(np.int64)))
    conditioned = net.config.condition_on_planner
    with torch.no_grad():
        ids = b.planner[:, None].expand(-1, K) if conditioned else torch.zeros(len(b), K, dtype=torch.long)
        moves = decode_actions(Policy(net, "ddim", 10).sample_actions(b.observation(), ids))
        current = moves[:, :, CURRENT_STEP]  # [B, K, 2]
        expert = b.actions[:, CURRENT_STEP]  # [B, 2]
        hit = (current == expert[:, None]).all(-1)
        distinct = np.mean([len({tuple(x) for x in c.tolist()}) for c in current])
        print(
            f"{ckpt} step {extra.get('step')}: {len(b)} windows; a sample is the expert's move "
            f"{hit.float().mean():.3f}, one of {K} is {hit.any(1).float().mean():.3f}; sampled stay "
            f"{(current == 0).all(-1).float().mean():.3f}; {distinct:.2f} distinct moves per window"
        )
        if net.action_head is not None:
            planner = b.planner if conditioned else None
            head = net.action_logits(net.encode(b, planner), planner).argmax(-1) - 2
            head_hit = (head[:, CURRENT_STEP] == expert).all(-1).float().mean()
            print(f"  action head argmax is the expert's move {head_hit:.3f}")


def main() -> None:
    sample_spread(*sys.argv[1:4])


if __name__ == "__main__":
    main()
