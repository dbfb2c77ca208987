"""Writes examples/sensors/, a dataset directory made with pandas (docs/data-format.md's recipe):
python examples/make_sensors.py (numpy and pandas)."""
import json, os
import numpy as np, pandas as pd

out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "sensors")
os.makedirs(out, exist_ok=True)
rng = np.random.default_rng(0)
n = 240
grip = rng.choice(["pinch, precision", "power"], size=n)          # a state holding a comma
force = np.where(grip == "power", 3.0, 1.0)[:, None] + rng.normal(scale=0.3, size=(n, 3))
df = pd.DataFrame(force, columns=["f1", "f2", "f3"])
df["angle"] = np.where(grip == "power", 0.2, 1.1) + rng.normal(scale=0.1, size=n)
df["grip"] = grip
df.loc[::17, "f2"] = np.nan                                          # missing: written empty
df.to_csv(os.path.join(out, "data.csv"))                             # with pandas' index column
streams = [
    {"name": "force", "group": "O", "kind": "continuous", "columns": ["f1", "f2", "f3"]},
    {"name": "angle", "group": "A", "kind": "continuous", "columns": ["angle"]},
    {"name": "grip", "group": "T", "kind": "discrete", "columns": ["grip"],
     "states": sorted(df["grip"].unique())},
]
manifest = {"format": "latentbn-streams", "version": 1, "csv": "data.csv", "streams": streams,
            "split": {"seed": 0, "test_fraction": 0.3},
            "question": {"target": "grip", "evidence_groups": ["O", "A"]}}
with open(os.path.join(out, "streams.json"), "w") as f:
    json.dump(manifest, f, indent=1)
