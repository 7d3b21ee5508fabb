"""Compare the eval records of two code versions (same seed, method, noise): outcome fields must be equal."""
import glob, json, sys, statistics
def load(d):
    out = {}
    for f in glob.glob(d + "/*.json"):
        r = json.load(open(f))
        if "seed" in r:
            out[(r["method"], r["noise"], r["seed"])] = r
    return out
old, new = load(sys.argv[1]), load(sys.argv[2])
fields = ["collided", "min_distance", "statuses", "tracking_rms", "progress_ratio", "steps", "fallback_steps",
          "negative_activations", "guard", "max_cbf_violation"]
rows = {}
for k, r in new.items():
    if k not in old or r.get("error") is not None:
        continue
    o = old[k]
    same = all(o.get(f) == r.get(f) for f in fields)
    m = rows.setdefault(k[0], {"n": 0, "same": 0, "diff": [], "t_old": [], "t_new": []})
    m["n"] += 1; m["same"] += same
    if not same:
        m["diff"].append((k[2], [f for f in fields if o.get(f) != r.get(f)]))
    m["t_old"].append(o["step_us"]["median"] if isinstance(o.get("step_us"), dict) else o.get("step_us"))
    m["t_new"].append(r["step_us"]["median"] if isinstance(r.get("step_us"), dict) else r.get("step_us"))
print("| method | runs compared | identical outcome fields | differing (seed: fields) |")
print("|---|---|---|---|")
for m, v in rows.items():
    print(f"| {m} | {v['n']} | {v['same']} | {v['diff'][:5] or '–'} |")
