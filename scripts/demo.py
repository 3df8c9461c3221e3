"""Demo: bake the built-in Cornell box with the radiosity core, print a summary, write a picture.

    python scripts/demo.py [--out DIR] [--patch-size METRES] [--form-factors raycast] [--solver gauss_seidel]
"""
import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from radiosity_addon.core import bake  # noqa: E402
from picture import render_patches, to_srgb8, write_png  # noqa: E402
from tests.support.scenes import cornell_box  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out", help="output folder (default: out)")
    ap.add_argument("--patch-size", type=float, default=0.02, help="patch edge in metres (default 0.02: about 5,000 patches)")
    ap.add_argument("--form-factors", default="raycast")
    ap.add_argument("--solver", default="gauss_seidel")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    scene, groups = cornell_box()

    def progress(fraction, message):
        print(f"\r  {fraction * 100:5.1f}%  {message:<60}", end="", flush=True)

    t = time.perf_counter()
    result = bake(scene, patch_size=args.patch_size, form_factors=args.form_factors, solver=args.solver,
                  progress=progress)
    print(f"\nbaked {result.stats['n_patches']} patches in {time.perf_counter() - t:.2f} s")
    for stage, seconds in result.stats["timings"].items():
        print(f"  {stage:<14} {seconds:7.3f} s")
    print(f"  solver {result.stats['solver']}: {result.stats['iterations']} iterations, "
          f"residual {result.stats['residual']:.2e}; {result.stats['rays']:,} rays; "
          f"peak memory {result.stats['peak_rss_bytes'] / 2**20:.0f} MiB")
    L = result.face_radiosity / np.pi
    A = scene.face_area
    print("mean radiance B/pi per surface (W m^-2 sr^-1, linear RGB):")
    for name, idx in groups.items():
        mean = (L[idx] * A[idx, None]).sum(axis=0) / A[idx].sum()
        print(f"  {name:<12} {mean[0]:.4f} {mean[1]:.4f} {mean[2]:.4f}")
    img = render_patches(result, eye=(0.278, 0.273, -0.800), target=(0.278, 0.273, 0.0))
    path = os.path.join(args.out, "cornell_radiosity.png")
    write_png(path, to_srgb8(img, exposure=1.6))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
