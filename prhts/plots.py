"""Figures of the model itself (the analysis figures live with the sweep)."""

import sys
from pathlib import Path

import matplotlib.pyplot as plt

from .characteristic import static_characteristic
from .parameters import TorqueConverterParams


def plot_converter_characteristic(path: Path, params: TorqueConverterParams | None = None) -> Path:
    """Torque ratio, efficiency and pump torque against speed ratio, saved to ``path``."""
    c = static_characteristic(params)
    eta, sr_eta = c.peak_efficiency
    fig, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
    ax.plot(c.speed_ratio, c.torque_ratio, label="torque ratio  $-T_t/T_p$")
    ax.plot(c.speed_ratio, c.efficiency, label="efficiency  $\\eta$")
    ax.axhline(1.0, color="0.7", lw=0.8)
    ax.axvline(c.coupling_point, color="0.7", lw=0.8, ls="--")
    ax.annotate(f"stall TR = {c.stall_torque_ratio:.2f}", (0.0, c.stall_torque_ratio), (0.05, 2.55))
    ax.annotate(f"coupling point {c.coupling_point:.3f}", (c.coupling_point, 1.0), (0.52, 0.35))
    ax.annotate(f"peak $\\eta$ = {eta:.3f} at {sr_eta:.2f}", (sr_eta, eta), (0.35, 1.05))
    ax.set_xlabel("speed ratio  $n_t / n_p$")
    ax.set_ylabel("torque ratio, efficiency")
    right = ax.twinx()
    right.plot(c.speed_ratio, c.pump_torque, color="C2", ls=":", label="pump torque")
    right.set_ylabel(f"pump torque at {c.pump_speed:.0f} rad/s  (N m)", color="C2")
    ax.legend(loc="upper right")
    ax.set_title("Torque converter static characteristic (stator on one-way clutch)")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(
        prog="python -m prhts.plots",
        description="the torque converter's static characteristic at the default parameters",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("results/torque_converter_characteristic.png"),
        help="figure to write (docs/ holds ours)",
    )
    args = parser.parse_args(argv)
    try:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        print(plot_converter_characteristic(args.out))
    except (OSError, ValueError) as err:
        print(f"error: --out {args.out}: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
