"""One line per (world seed, preset) from the runs bench/worlds.sh wrote:
python3 bench/worlds_table.py OUTDIR SEED... -- PRESET..."""
import json
import sys

args = sys.argv[1:]
out = args[0]
split = args.index("--")
seeds, presets = args[1:split], args[split + 1:]
print("| world | preset | hand-over | pouring | tool-use | dish-washing | overall | soft | 5-NN | "
      "ceiling (h/p/t/d) | neighbours of task | SHD | states K | mean max weight | seconds |")
print("|---|" + "---|" * 14)
for s in seeds:
    for p in presets:
        r = json.load(open(f"{out}/run{s}-{p}/report.json"))
        t = open(f"{out}/run{s}-{p}.time").read().strip()
        acc = [f"{100 * a:.0f}" for a in r["accuracy_per_task"]]
        ceil = r.get("ceiling_accuracy_per_task") or []
        edges = r["edges"]
        nb = sorted({a if b == "task" else b for a, b in edges if "task" in (a, b)})
        streams = r["streams"]
        ks = " ".join(f"{n}:{v['states']}" for n, v in streams.items())
        mw = sorted(v["states_mean_max_weight"] for v in streams.values())
        soft = r.get("soft_evidence") or {}
        print(f"| {s} | {p} | {' | '.join(acc)} | {100 * r['accuracy']:.1f} | "
              f"{100 * soft.get('accuracy', float('nan')):.1f} | {100 * r['baseline_accuracy']:.1f} | "
              f"{'/'.join(f'{100 * c:.0f}' for c in ceil)} | {', '.join(nb)} | {r['shd']} | {ks} | "
              f"{mw[len(mw) // 2]:.2f} (median) | {t} |")
