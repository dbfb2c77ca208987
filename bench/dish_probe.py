"""Where dish-washing is lost, for the README's "Why, measured".

    /work/venv/bin/python bench/dish_probe.py WORLD RUNDIR

WORLD is a `latentbn grasp generate` directory, RUNDIR a `latentbn run --data WORLD` directory
(its `states.csv` holds the training rows' states, in the world's row order without the test
split). The tutor calls a glass or mug grasp dish-washing when it comes from above (approach
within 53 degrees of -z) or holds the rim (centre of contacts in the top 15 % of the height).
For the glasses' and mugs' training rows this prints
* the palm height (`upos_z`, in object heights) of side grasps at the rim and elsewhere;
* per `upos` state and per `dir` state, how many grasps of each kind it holds;
* balanced accuracy of boosted trees telling a side grasp at the rim from the other side grasps
  by each A stream's raw columns and by all of them (5-fold cross-validation);
* 5-fold cross-validated full tables p(task | obcl, upos, dir) over the run's states: the share
  of dish-washing rows of each kind they get right.
Needs numpy, pandas and scikit-learn.
"""
import json
import sys

import numpy as np
import pandas as pd
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.model_selection import StratifiedKFold, cross_val_score


def main(world, run):
    grasps = pd.read_csv(f"{world}/grasps.csv")
    test = set(json.load(open(f"{world}/streams.json"))["split"]["test"])
    train = grasps.iloc[[i for i in range(len(grasps)) if i not in test]].reset_index(drop=True)
    states = pd.read_csv(f"{run}/states.csv")
    assert (train.task.values == states.task.values).all(), "RUNDIR is not a run on WORLD"
    kind = np.where(
        train.dir_zz < -0.6,
        "from above",
        np.where(train.coc_z > 0.85 * train.size_z, "side, rim", "side, other"),
    )
    cups = train.obcl.isin(["glass", "mug"]).values
    side = cups & (kind != "from above")
    print("palm height (object heights) of glass and mug side grasps:")
    print(train[side].groupby(kind[side]).upos_z.describe()[["count", "mean", "min", "50%", "max"]])
    for stream in ["upos", "dir"]:
        print(f"\nglass and mug grasps per {stream} state:")
        print(pd.crosstab(states[stream][cups], kind[cups]))
    rim = kind[side] == "side, rim"
    cols = lambda p: [c for c in train.columns if c.startswith(p + "_")]
    print("\nside grasp at the rim or not, boosted trees, balanced accuracy (5-fold):")
    for name, cs in [
        ("upos", cols("upos")),
        ("dir", cols("dir")),
        ("fcfg", cols("fcfg")),
        ("upos + dir + fcfg", cols("upos") + cols("dir") + cols("fcfg")),
    ]:
        acc = cross_val_score(
            HistGradientBoostingClassifier(random_state=0),
            train[side][cs].values,
            rim,
            cv=5,
            scoring="balanced_accuracy",
        ).mean()
        print(f"  {name}: {acc:.3f}")
    y = states.task.values
    key = states[["obcl", "upos", "dir"]].astype(str).agg("|".join, axis=1).values
    pred = np.empty(len(y), dtype=object)
    for fit, held in StratifiedKFold(5, shuffle=True, random_state=0).split(states, y):
        table = pd.crosstab(key[fit], y[fit])
        for i in held:
            pred[i] = table.loc[key[i]].idxmax() if key[i] in table.index else "pouring"
    print("\ndish-washing rows right under a full table p(task | obcl, upos, dir), 5-fold:")
    for k in ["from above", "side, rim"]:
        rows = (y == "dish-washing") & (kind == k)
        print(f"  {k}: {(pred[rows] == y[rows]).mean():.2f} of {rows.sum()}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
