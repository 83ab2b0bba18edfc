"""Write the expert demonstrations used by ``examples/irl_scalar_lqg.toml``.

Usage::

    python examples/make_irl_scalar_lqg_demo.py [PATH] [--seed 0]

PATH defaults to ``irl_scalar_lqg_demo.npz`` next to this script. The file holds 200 transitions
(40 initial states U[-1, 1] × 5 steps of the expert u = -0.588 s with action noise N(0, 0.05²))
of the scalar LQG A = B = Q = R = 1 (thesis §3.4.3.1), without rewards.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from frugalrl.irl.entry import write_scalar_lqg_demo


def main() -> None:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "path", nargs="?", default=str(Path(__file__).with_name("irl_scalar_lqg_demo.npz"))
    )
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print(f"wrote {write_scalar_lqg_demo(args.path, seed=args.seed)}")


if __name__ == "__main__":
    main()
