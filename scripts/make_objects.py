"""Generate (or reuse from the cache) a set of irregular objects under assets/objects/.

    python scripts/make_objects.py --n 6 --seed 0 [--out assets/objects] [--kinds L,T,star,taper]

Each object is a random trimesh solid decomposed by coacd; see helom/objects/irregular.py.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from tqdm import tqdm  # noqa: E402

from helom.objects import DEFAULT_CACHE, IRREGULAR_KINDS, get_irregular, sample_irregular_specs  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=6, help="number of objects")
    ap.add_argument("--seed", type=int, default=0, help="seed of the set (sizes, masses, shape seeds)")
    ap.add_argument("--out", type=Path, default=DEFAULT_CACHE, help="cache folder")
    ap.add_argument("--kinds", default=",".join(IRREGULAR_KINDS), help="comma-separated shape kinds")
    args = ap.parse_args(argv)
    kinds = tuple(k for k in args.kinds.split(",") if k)
    bad = [k for k in kinds if k not in IRREGULAR_KINDS]
    if bad:
        ap.error(f"--kinds: unknown {bad}, expected some of {IRREGULAR_KINDS}")

    specs = sample_irregular_specs(args.n, seed=args.seed, kinds=kinds)
    rows = []
    t0 = time.perf_counter()
    for spec in tqdm(specs, desc="objects", unit="obj"):
        obj = get_irregular(spec, cache_dir=args.out)
        rows.append(
            {
                "name": obj.name,
                "pieces": len(obj.piece_paths),
                "mass": obj.mass,
                "size": [round(s, 4) for s in obj.size.tolist()],
            }
        )
    index = args.out / f"set_n{args.n}_seed{args.seed}.json"
    index.write_text(
        json.dumps({"n": args.n, "seed": args.seed, "kinds": list(kinds), "objects": rows}, indent=1)
    )
    for r in rows:
        print(f"{r['name']:32s} pieces={r['pieces']:2d} mass={r['mass']:6.2f} kg size={r['size']}")
    print(f"{len(rows)} objects in {args.out} ({time.perf_counter() - t0:.1f} s); index: {index}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
