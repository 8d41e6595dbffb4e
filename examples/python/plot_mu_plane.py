"""Plot the manipulability μ of the PHANToM Omni over the plane X = 0 (the arm's plane at θ1 = 0).

    python examples/python/plot_mu_plane.py [--index inverse-condition|yoshikawa|min-singular-value]
                                            [--spacing MM] [--out FILE.png]

Points outside the real workspace (RW) are blank; the RW boundary is drawn in black. With --spec, the device
and user frame of a spec's [device] table are used, and the layer of its EW's sample points nearest to X = 0
(at the spec's placement, `Evaluation.sample_points`) is overlaid.
Needs matplotlib; without it the script says so and exits 0.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

import muplace


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--index", default="inverse-condition")
    parser.add_argument("--spacing", type=float, default=1.0, help="grid spacing, mm")
    parser.add_argument("--spec", help="a spec file: its device, and its EW's samples nearest to X = 0 at its placement")
    parser.add_argument("--out", default="mu_plane_x0.png")
    args = parser.parse_args()

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: pip install matplotlib to draw the plot")
        return 0

    spec = muplace.Spec.from_file(args.spec) if args.spec else None
    device = spec.device if spec else muplace.Device("phantom-omni")
    z = np.arange(-100.0, 300.0 + args.spacing, args.spacing)
    y = np.arange(-200.0, 300.0 + args.spacing, args.spacing)
    zz, yy = np.meshgrid(z, y)
    points = np.stack([np.zeros(zz.size), yy.ravel(), zz.ravel()], axis=-1)
    mu, reachable = device.manipulability(points, index=args.index)
    field = np.where(reachable, mu, np.nan).reshape(zz.shape)

    fig, ax = plt.subplots(figsize=(7, 7))
    image = ax.pcolormesh(zz, yy, field, shading="auto", cmap="viridis")
    ax.contour(zz, yy, reachable.reshape(zz.shape).astype(float), levels=[0.5], colors="black", linewidths=1)
    fig.colorbar(image, ax=ax, label=f"μ ({args.index})")
    if spec is not None and spec.placement is not None:
        ev = spec.evaluate()
        pts = ev.sample_points
        x_slab = pts[np.argmin(np.abs(pts[:, 0])), 0]  # the layer of samples nearest to X = 0
        near = np.abs(pts[:, 0] - x_slab) < 1e-6
        label = f"EW samples at X = {x_slab:.1f} mm (μ_v = {ev.mu_v:.4f})"
        ax.scatter(pts[near, 2], pts[near, 1], s=2, c="white", alpha=0.35, linewidths=0, label=label)
        ax.legend(loc="upper right")
    ax.set_xlabel("Z (mm, towards the user)")
    ax.set_ylabel("Y (mm, up)")
    ax.set_aspect("equal")
    ax.set_title(f"{device.name}: μ over the plane X = 0")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
