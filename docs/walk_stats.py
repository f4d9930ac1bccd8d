"""How the neighbours rule resolves the wavy plane's samples, per walk bound (--max-walk).

    python docs/walk_stats.py [SIZE] [SAMPLES]

Prints, for each bound, how many footprint samples were ray-tested, resolved off the pixel's own
triangle by the candidates, resolved by the walk, made background, and left to the fallback (the
centre triangle's field), from the render's ``info["neighbour_samples"]``.
"""
import sys
from importlib import resources
from pathlib import Path

import clrender

size = int(sys.argv[1]) if len(sys.argv) > 1 else 96
samples = int(sys.argv[2]) if len(sys.argv) > 2 else 16
scene = clrender.Scene.from_file(Path(str(resources.files("clrender.datasets") / "bench" / "wavy_plane.toml")))
scene = scene.with_size(size, size)
print(f"wavy plane, {size}x{size}, footprint x{samples}, --edges neighbours")
print(f"{'max_walk':>8} {'tested':>8} {'off centre':>10} {'walked':>8} {'background':>10} {'fallback':>8}")
for steps in (0, 4, 9, 16, 32, 64):
    res = clrender.render(scene, mode="footprint", samples=samples, edges="neighbours", max_walk=steps, device=0)
    st = res.info["neighbour_samples"]
    print(f"{steps:>8} {st['tested']:>8} {st['off_centre']:>10} {st['walked']:>8} {st['background']:>10} "
          f"{st['fallback']:>8}")
