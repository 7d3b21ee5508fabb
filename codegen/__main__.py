"""``python -m codegen [--out DIR] [--artifact NAME ...] [--n-max N]``: emit C sources and manifests.

``make generate`` runs it for every artifact of ``codegen/registry.py`` (``core`` into DIR, ``franka`` into
DIR/franka); ``--artifact core`` regenerates the core library's code alone, without any robot package.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from codegen.config import CodegenConfig
from codegen.emit import REPO_ROOT, generate_all
from codegen.registry import ARTIFACTS


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m codegen", description=__doc__)
    p.add_argument("--out", type=Path, default=REPO_ROOT / "generated", help="generated root folder")
    p.add_argument("--artifact", action="append", choices=sorted(ARTIFACTS), default=None,
                   help="artifact to generate (repeatable; default: all)")
    p.add_argument("--n-max", type=int, default=CodegenConfig.n_max, help="largest polygon vertex count")
    p.add_argument("--k-max", type=int, default=CodegenConfig.k_max, help="largest polyhedron vertex count")
    args = p.parse_args(argv)
    if args.n_max < 3 or args.k_max < 4:
        p.error("--n-max must be >= 3 and --k-max >= 4")
    cfg = CodegenConfig(n_max=args.n_max, k_max=args.k_max)
    for name in args.artifact or list(ARTIFACTS):
        t0 = time.perf_counter()
        (man,) = generate_all(args.out, cfg, [name])
        print(
            f"generated {name}: {len(man['functions'])} functions into {args.out / ARTIFACTS[name].subdir} "
            f"(hash {man['hash'][:12]}, {time.perf_counter() - t0:.1f} s)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
