"""What the raw grasp features say about the task, for the README's "Why, measured".

    /work/venv/bin/python bench/task_probes.py WORLD [WORLD ...]

WORLD is a `latentbn grasp generate` directory. Per world it prints
* boosted trees (scikit-learn's HistGradientBoostingClassifier) trained on the training split's
  raw A + O features (obcl one-hot) and scored on the test split, per task and overall;
* for the first world, 5-fold cross-validation on the training rows of full tables
  p(task | obcl, upos states, dir states), each stream's states from its own Gaussian mixture
  (full covariances) — the most a network over per-stream states of those two could say —
  and of boosted trees on upos, dir (the hand's rotation matrix) and obcl.
Needs numpy and scikit-learn.
"""
import csv
import json
import sys

import numpy as np
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.mixture import GaussianMixture
from sklearn.model_selection import KFold, cross_val_predict, cross_val_score
from sklearn.preprocessing import OneHotEncoder

TASKS = ["hand-over", "pouring", "tool-use", "dish-washing"]


def load(world):
    d = json.load(open(f"{world}/streams.json"))
    rows = list(csv.DictReader(open(f"{world}/grasps.csv")))
    test = np.array([i in set(d["split"]["test"]) for i in range(len(rows))])
    return d, rows, test


def columns(rows, stream):
    return np.array([[float(r[c]) for c in r if c.startswith(stream + "_") or c == stream] for r in rows])


def one_hot(values):
    return (values[:, None] == np.unique(values)[None, :]) * 1.0


def per_task(pred, y):
    return [round(100 * (pred[y == t] == t).mean()) for t in TASKS], round(100 * (pred == y).mean(), 1)


def main(worlds):
    for k, world in enumerate(worlds):
        d, rows, test = load(world)
        y = np.array([r["task"] for r in rows])
        ao = [s["name"] for s in d["streams"] if s["group"] in ("A", "O") and s["kind"] == "continuous"]
        X = np.hstack([columns(rows, s) for s in ao] + [one_hot(np.array([r["obcl"] for r in rows]))])
        m = HistGradientBoostingClassifier(random_state=0).fit(X[~test], y[~test])
        print(world, "boosted trees, A + O, test split:", *per_task(m.predict(X[test]), y[test]))
        if k > 0:
            continue
        train = [r for r, t in zip(rows, test) if not t]
        yt = y[~test]
        folds = KFold(5, shuffle=True, random_state=0)
        p = cross_val_predict(HistGradientBoostingClassifier(random_state=0), X[~test], yt, cv=folds)
        print(world, "boosted trees, A + O, 5-fold on training rows:", *per_task(p, yt))
        obcl = np.array([r["obcl"] for r in train])

        def states(stream, k):
            u = columns(train, stream)
            u = (u - u.mean(0)) / u.std(0)
            return GaussianMixture(k, covariance_type="full", random_state=0, n_init=2).fit(u).predict(u)

        for ku, kd in [(3, 2), (3, 4), (3, 8), (6, 8), (8, 8), (3, 16), (3, 24)]:
            cell = np.array([f"{o}_{a}_{b}" for o, a, b in zip(obcl, states("upos", ku), states("dir", kd))])
            Xc = OneHotEncoder(handle_unknown="ignore").fit_transform(cell.reshape(-1, 1))
            acc = cross_val_score(LogisticRegression(C=100, max_iter=3000), Xc, yt, cv=folds).mean()
            print(world, f"table p(task | obcl, upos:{ku}, dir:{kd}), 5-fold: {100 * acc:.1f} %")
        Xr = np.hstack([columns(train, "upos"), columns(train, "dir"), one_hot(obcl)])
        p = cross_val_predict(HistGradientBoostingClassifier(random_state=0), Xr, yt, cv=folds)
        print(world, "boosted trees, upos + dir + obcl, 5-fold:", *per_task(p, yt))


if __name__ == "__main__":
    main(sys.argv[1:])
