"""``python -m codegen [--out DIR] [--n-max N]``: emit C sources and the manifest (``make generate``)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from codegen.config import CodegenConfig
from codegen.emit import REPO_ROOT, generate


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m codegen", description=__doc__)
    p.add_argument("--out", type=Path, default=REPO_ROOT / "generated", help="output folder")
    p.add_argument("--n-max", type=int, default=CodegenConfig.n_max, help="largest polygon vertex count")
    p.add_argument("--k-max", type=int, default=CodegenConfig.k_max, help="largest polyhedron vertex count")
    args = p.parse_args(argv)
    if args.n_max < 3 or args.k_max < 4:
        p.error("--n-max must be >= 3 and --k-max >= 4")
    t0 = time.perf_counter()
    cfg = CodegenConfig(n_max=args.n_max, k_max=args.k_max)
    man = generate(args.out, cfg)
    print(
        f"generated {len(man['functions'])} functions into {args.out} "
        f"(hash {man['hash'][:12]}, {time.perf_counter() - t0:.1f} s)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
