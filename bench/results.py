#!/usr/bin/env python3
"""docs/results.md from the run directories bench/results.sh writes (their report.json):
the grasp world's Table I over several worlds, the paper's configuration beside the default,
a generated world's recovery, the real data sets with every discretiser under the same search,
the model's states against each discretiser paired over every split and world
(bench/paired.py), and the real data with 2 % of their cells missing. Nothing in the page is typed by hand: rerun
`bash bench/results.sh` to regenerate it.

Usage: python3 bench/results.py OUT > docs/results.md      (OUT as bench/results.sh left it)
"""

import json
import os
import sys

from paired import HEADER as PAIRED_HEADER, paired_rows


def load(out, name):
    path = os.path.join(out, name, "report.json")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)


def pct(x):
    return "—" if x is None else f"{100 * x:.1f} %"


def cell(v, fmt):
    return "—" if v is None else fmt.format(v)


def f1(p, r):
    return 2 * p * r / (p + r) if p + r else 0.0


def skeleton(r):
    truth = {tuple(sorted(x)) for x in r["true_edges"] or []}
    learned = {tuple(sorted(x)) for x in r["edges"]}
    p = len(truth & learned) / max(len(learned), 1)
    rc = len(truth & learned) / max(len(truth), 1)
    return p, rc, f1(p, rc)


def pattern(acc):
    """The paper's Table I pattern: three tasks at >= 75 %, hand-over (the first) the lowest."""
    return sum(a >= 0.75 for a in acc[1:]) == 3 and acc[0] == min(acc)


def k_range(states):
    ks = sorted(k for _, k in states)
    if not ks:
        return "—"
    return f"{ks[0]}–{ks[-1]}" if ks[0] != ks[-1] else str(ks[0])


def discretiser_rows(r, run):
    """One Markdown row per discretiser of a run's report (bench/real/table.py uses it too)."""
    rows = []
    for x in r.get("discretisers") or []:
        rows.append(
            "| {} | {} | {} | {} | {} | {} / {} / {} | {} | {} | {:.2f} |".format(
                run,
                x["name"],
                k_range(x["states"]),
                x["edges"],
                cell(x["shd"], "{}"),
                cell(x["skeleton_precision"], "{:.2f}"),
                cell(x["skeleton_recall"], "{:.2f}"),
                cell(x["skeleton_f1"], "{:.2f}"),
                pct(x["accuracy"]),
                cell(x["target_log_likelihood"], "{:.3f}"),
                x["test_density"],
            )
        )
    return rows


DISCRETISER_HEADER = (
    "| data | discretiser | K | edges | SHD | skeleton P / R / F1 | accuracy | "
    "mean ln p(target \\| evidence) | density |\n|---|---|---|---|---|---|---|---|---|"
)


def grasp_section(out, seeds):
    print("## The grasp world: Table I over worlds\n")
    print(
        "`latentbn grasp generate --seed S` (the default size; seed 1 is the built-in world), "
        "then `latentbn run --data … --no-figures` with the defaults, and with `--preset paper` "
        "(states = inducing points by ψ1, M = 10, BIC) on the first world. Accuracy of argmax "
        "p(task | A, O streams) on the test grasps; *soft*: each state's likelihood at the test "
        "row (its weight over its prior) as virtual evidence; 5-NN: five nearest neighbours on the raw A + O features; the "
        "pattern: three tasks at ≥ 75 % with hand-over the most confused (the paper's Table I); "
        "held-out check: the learned network's mean ln p(test row) minus the generator's "
        "structure's over the same states.\n"
    )
    print(
        "| world | configuration | hand-over | pouring | tool-use | dish-washing | overall | soft "
        "| 5-NN | pattern | neighbours of task | SHD | held-out check (nats a row) | run |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    overall, knn, patterns, runs = [], [], 0, 0
    for s in seeds:
        for preset in ["default", "paper"]:
            r = load(out, f"grasp{s}-{preset}")
            if r is None:
                continue
            acc = r["accuracy_per_task"]
            nb = sorted({a if b == "task" else b for a, b in r["edges"] if "task" in (a, b)})
            soft = (r.get("soft_evidence") or {}).get("accuracy")
            held = r.get("structure_test_log_likelihood")
            check = "—" if not held else f"{held['learned'] - held['truth']:+.2f}"
            p = pattern(acc)
            if preset == "default":
                overall.append(r["accuracy"])
                knn.append(r["baseline_accuracy"])
                patterns += p
                runs += 1
            print(
                f"| {s} | {preset} | "
                + " | ".join(f"{100 * a:.0f} %" for a in acc)
                + f" | {pct(r['accuracy'])} | {pct(soft)} | {pct(r['baseline_accuracy'])} | "
                f"{'yes' if p else 'no'} | {', '.join(nb)} | {r['shd']} | {check} | "
                f"{r['seconds']['total']:.0f} s |"
            )
    if runs:
        print(
            f"\nOver the {runs} worlds with the defaults: mean overall "
            f"{100 * sum(overall) / runs:.1f} % against the 5-NN's {100 * sum(knn) / runs:.1f} %; "
            f"the pattern on {patterns} of {runs}.\n"
        )


def recovery_section(out, name, command):
    r = load(out, name)
    if r is None or not r.get("recovery"):
        return
    rec = r["recovery"]
    aris = sorted(s["ari"] for s in rec["streams"].values())
    within = sum(abs(s["states_chosen"] - s["states_true"]) <= 1 for s in rec["streams"].values())
    print("## A world whose truth is known\n")
    print(f"`{command}`, then `latentbn run --data … --no-figures` (defaults).\n")
    print(
        "| continuous streams | median ARI | K within ±1 of the truth | SHD | skeleton precision "
        "/ recall | query KL (evidence-ignoring baseline) | run |"
    )
    print("|---|---|---|---|---|---|---|")
    print(
        f"| {len(aris)} | {aris[len(aris) // 2]:.3f} | {within} of {len(aris)} | {rec['shd']} | "
        f"{rec['skeleton_precision']:.2f} / {rec['skeleton_recall']:.2f} | "
        f"{rec['query_kl']:.4f} ({rec['query_kl_baseline']:.4f}) | {r['seconds']['total']:.0f} s |"
    )
    rows = discretiser_rows(r, "generated")
    if rows:
        print("\nThe same search over other discretisations of the same rows:\n")
        print(DISCRETISER_HEADER)
        print("\n".join(rows))
    print()


def real_section(out, seeds):
    print("## Real data, and the discretisers side by side\n")
    print(
        "`python3 bench/real/make_real.py OUT --seed S` (Sachs et al. 2005 flow cytometry, "
        "7 466 cells × 11 proteins with the 17-arc consensus network; the UCI multiple-feature "
        "digits, 2 000 digits in six views and the digit as the question; the seed draws the "
        "70/30 split), then `latentbn run --data … --no-figures`. Every discretiser's states go "
        "through the model's own search and K machinery; *density* is the test rows' mean "
        "ln p_net(states) + Σ ln N(y | state) with the same per-state Gaussians for every rule "
        "([method.md](method.md)).\n"
    )
    if len(seeds) > 4:
        print(f"The first four splits of {len(seeds)}; any run's table: "
              "`python3 bench/real/table.py RUNDIR…`.\n")
    print(DISCRETISER_HEADER)
    knn = []
    for s in seeds[:4]:
        for data in ["sachs", "mfeat"]:
            r = load(out, f"{data}-{s}")
            if r is None:
                continue
            print("\n".join(discretiser_rows(r, f"{data} ({s})")))
            if r.get("baseline_accuracy") is not None:
                knn.append(f"{pct(r['baseline_accuracy'])} on split {s}")
    if knn:
        print(f"\nThe 5-NN on the digits' raw views: {', '.join(knn)}.")
    print()
    against_naive(out, seeds)


NAIVE = ["equal-frequency bins", "k-means"]


def against_naive(out, seeds):
    """Issue 28's lines per split: the model's states against the naive discretisers
    (equal-frequency bins and k-means, under the same search) — SHD below the lower of theirs
    and skeleton F1 at least the higher on data with a consensus network; accuracy above
    k-means' and within 1.5 points of the 5-NN on data with a question."""
    structure, question = [], []
    for s in seeds:
        for data in ["sachs", "mfeat"]:
            r = load(out, f"{data}-{s}")
            if r is None or not r.get("discretisers"):
                continue
            ours = r["discretisers"][0]
            naive = [x for x in r["discretisers"] if x["name"] in NAIVE]
            if ours["shd"] is not None:
                shd = min(x["shd"] for x in naive)
                f = max(x["skeleton_f1"] for x in naive)
                met = ours["shd"] < shd and ours["skeleton_f1"] >= f
                structure.append((s, ours["shd"], ours["skeleton_f1"], shd, f, met))
            if ours["accuracy"] is not None:
                km = next(x["accuracy"] for x in naive if x["name"] == "k-means")
                knn = r["baseline_accuracy"]
                question.append((s, ours["accuracy"], km, knn,
                                 ours["accuracy"] > km, knn - ours["accuracy"] <= 0.015))
    if structure:
        print("Sachs, the model's states against the naive discretisers of each split: the lower "
              "SHD and the higher skeleton F1 of equal-frequency bins and k-means, each under the "
              "same search (the issue's line: SHD below, F1 at least):\n")
        print("| split | ours: SHD | F1 | best naive: SHD | F1 | both met |\n|---|---|---|---|---|---|")
        for s, a, fa, b, fb, met in structure:
            print(f"| {s} | {a} | {fa:.2f} | {b} | {fb:.2f} | {'yes' if met else 'no'} |")
        n = len(structure)
        mean = lambda i: sum(x[i] for x in structure) / n
        print(f"| mean | {mean(1):.2f} | {mean(2):.2f} | {mean(3):.2f} | {mean(4):.2f} | "
              f"{sum(x[5] for x in structure)} of {n} |\n")
    if question:
        print("The digits, the model's network against k-means states under the same search and "
              "the 5-NN on the raw views:\n")
        print("| split | ours | k-means | 5-NN | above k-means | within 1.5 of the 5-NN |\n"
              "|---|---|---|---|---|---|")
        for s, a, km, knn, above, near in question:
            print(f"| {s} | {pct(a)} | {pct(km)} | {pct(knn)} | {'yes' if above else 'no'} | "
                  f"{'yes' if near else 'no'} |")
        n = len(question)
        mean = lambda i: sum(x[i] for x in question) / n
        print(f"| mean | {pct(mean(1))} | {pct(mean(2))} | {pct(mean(3))} | "
              f"{sum(x[4] for x in question)} of {n} | {sum(x[5] for x in question)} of {n} |\n")


def paired_section(out, grasp, real):
    """The model's states against each discretiser, paired over the runs (bench/paired.py)."""
    sets = [
        ("Sachs", [load(out, f"sachs-{s}") for s in real]),
        ("the digits", [load(out, f"mfeat-{s}") for s in real]),
        ("the grasp world", [load(out, f"grasp{s}-default") for s in grasp]),
    ]
    sets = [(name, [r for r in rs if r and r.get("discretisers")]) for name, rs in sets]
    rows = paired_rows([(name, rs) for name, rs in sets if len(rs) > 1])
    if not rows:
        return
    print("## The model's states against each discretiser, over every run\n")
    print(
        "Per run, the model's row of the discretisers table minus another's, oriented so that "
        "a positive difference is in the model's favour (fewer SHD; more skeleton F1 or "
        "accuracy, in points); over the runs, the mean difference, a 95 % interval for it "
        "(Student's t) and the runs won / tied / lost. *The better naive* is, per run, the "
        "better of equal-frequency bins and k-means; *5-NN* the report's baseline on the raw "
        "features. On the grasp world the SHD is to the generator's declared structure, which "
        "is not a network over the states (issue 28 judges its structure by the held-out "
        "check instead). `python3 bench/paired.py --set NAME RUNDIR…` makes this table for any "
        "runs.\n"
    )
    print(PAIRED_HEADER)
    print("\n".join(rows))
    print()


def missing_section(out, seeds):
    lines = []
    for s in seeds:
        for data in ["mfeat", "sachs"]:
            full, gaps = load(out, f"{data}-{s}"), load(out, f"{data}-na-{s}")
            if full is None or gaps is None:
                continue
            cells = []
            for r in [full, gaps]:
                if data == "mfeat":
                    cells.append(f"{pct(r['accuracy'])} (5-NN {pct(r['baseline_accuracy'])})")
                else:
                    _, _, f = skeleton(r)
                    cells.append(f"SHD {r['shd']}, skeleton F1 {f:.2f}")
            lost = sum(m["cells"] for m in gaps.get("missing") or [])
            lines.append(f"| {data} | {s} | {cells[0]} | {cells[1]} | {lost} |")
    if not lines:
        return
    print("## Missing cells\n")
    print(
        "`python3 bench/real/blank.py IN OUT --seed S` blanks 2 % of every stream's cells of "
        "the real data (half empty, half `NA`, the digit included); both runs as above. "
        "Every row is kept.\n"
    )
    print("| data | split | complete | 2 % missing | cells missing |\n|---|---|---|---|---|")
    print("\n".join(lines))
    print()


def main():
    out = sys.argv[1]
    with open(os.path.join(out, "meta.json")) as f:
        meta = json.load(f)
    print("# Results\n")
    env = [
        f'{name}="{" ".join(meta[key])}"'
        for name, key, default in [
            ("GRASP_SEEDS", "grasp_seeds", ["1", "2", "3"]),
            ("REAL_SEEDS", "real_seeds", ["0", "1", "2", "3"]),
            ("MISSING_SEEDS", "missing_seeds", meta["real_seeds"][:4]),
        ]
        if meta.get(key, default) != default
    ]
    command = " ".join(env + ["bash bench/results.sh"])
    print(
        f"Generated by `{command}` on {meta['date']} (commit {meta['commit']}, "
        f"{meta['cores']} cores) from the run directories it wrote, by `bench/results.py`; "
        "do not edit by hand. Times are each whole `latentbn run`, comparison fits and the "
        "other discretisers' searches included. How each number is defined: "
        "[method.md](method.md); what was tried before and why the defaults are what they "
        "are: [notebook.md](notebook.md).\n"
    )
    grasp_section(out, meta["grasp_seeds"])
    recovery_section(out, "generated", meta["generated"])
    real_section(out, meta["real_seeds"])
    paired_section(out, meta["grasp_seeds"], meta["real_seeds"])
    missing_section(out, meta.get("missing_seeds", meta["real_seeds"]))


if __name__ == "__main__":
    main()
