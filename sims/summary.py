"""``python -m sims.summary OUT``: tell where the figures are and whether each run collided (``make sim``)."""

from __future__ import annotations

import json
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0] if argv else "out")
    runs = sorted(out.glob("**/metrics.json"))
    if not runs:
        print(f"no metrics.json under {out}")
        return 1
    print(f"\n{'run':<28} {'collided':<9} {'any body':<9} {'collisions':>10} {'min d_min [m]':>14} "
          f"{'any body [m]':>13}  figures")
    for m in runs:
        data = json.loads(m.read_text())
        dmin = data.get("min_distance", {})
        dmin_v = min(dmin.values()) if isinstance(dmin, dict) and dmin else float("nan")
        any_body = data.get("collided_any_body", "n/a")
        any_d = data.get("min_distance_any_body")
        any_txt = f"{any_d:>13.3f}" if isinstance(any_d, (int, float)) else f"{'n/a':>13}"
        figs = ", ".join(str(p) for p in sorted(m.parent.glob("*.png")))
        print(f"{str(m.parent.relative_to(out)):<28} {str(data.get('collided')):<9} {str(any_body):<9} "
              f"{data.get('collisions', 0):>10} {dmin_v:>14.3f} {any_txt}  {figs}")
    print("any body: Simulation 2's body referee (every URDF collision body and the block against the "
          "obstacles; there 'collided' is the same verdict); n/a where the robot is one body (Simulation 1).")
    return 0


if __name__ == "__main__":
    sys.exit(main())
