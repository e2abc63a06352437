"""The figure of docs/manoeuvres.md, "The observer on a start-up ramp": the observer-based LQR
of examples/startup_ramp_observer.toml, continuous and sampled at 100 Hz, with the true and
estimated bit speed, the estimate error, the table speed and the motor current.

    python scripts/observer_ramp.py [--out docs/figures]

The numbers of the table next to it come from the same runs (``scripts/doc_numbers.py``,
``observer_ramp_runs``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from doc_numbers import observer_ramp_runs  # noqa: E402

FILE = "observer_ramp.png"


def figure(runs: dict) -> plt.Figure:
    """Four panels over the first 15 s (the ramp and its end at t = 10 s)."""
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True, constrained_layout=True)
    styles = {"continuous": dict(color="C0"), "sampled": dict(color="C1", ls="--")}
    for name, res in runs.items():
        t = res.t
        keep = t <= 15.0
        style = styles[name]
        label = "continuous observer" if name == "continuous" else "sampled at 100 Hz"
        axes[0].plot(t[keep], res["bit_speed"][keep], lw=0.8, **style, label=f"bit, {label}")
        axes[0].plot(
            t[keep], res["bit_speed_estimate"][keep], lw=1.6, alpha=0.5, **style,
            label=f"estimate, {label}",
        )  # fmt: skip
        error = res["bit_speed_estimate"] - res["bit_speed"]
        axes[1].plot(t[keep], error[keep], lw=0.8, **style, label=label)
        axes[2].plot(t[keep], res["table_speed"][keep], lw=0.8, **style, label=label)
        axes[3].plot(t[keep], res["current"][keep], lw=0.8, **style, label=label)
    ramp = np.interp(np.linspace(0, 15, 151), [0.0, 10.0], [2.0, 11.6])
    axes[2].plot(np.linspace(0, 15, 151), ramp, color="k", lw=0.6, label="ω_d(t)")
    axes[0].set_ylabel("bit speed (rad/s)")
    axes[1].set_ylabel("estimate − bit (rad/s)")
    axes[2].set_ylabel("table speed (rad/s)")
    axes[3].set_ylabel("current (A)")
    axes[3].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[0].set_title("Observer-based LQR on the start-up ramp ω_d: 2 → 11.6 rad/s in 10 s")
    return fig


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    fig = figure(observer_ramp_runs())
    fig.savefig(args.out / FILE, dpi=110)
    print(f"wrote {args.out / FILE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
