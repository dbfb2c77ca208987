"""Quick look at a generated grasp world: object meshes with their grasp positions.

    latentbn grasp generate --out /tmp/world
    python scripts/plot_grasp_world.py /tmp/world screenshots/grasp_world.png

One column per object class (the first model of each); the mesh in grey, every grasp's palm
centre (`upos`) as a dot coloured by the tutor's task label, and the centres of contact (`coc`)
as small black dots. Needs numpy and matplotlib (bench/requirements-plot.txt).
"""
import csv
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

COLOURS = {"hand-over": "#1f77b4", "pouring": "#2ca02c", "tool-use": "#d62728", "dish-washing": "#ff7f0e"}


def read_obj(path):
    verts, faces = [], []
    for line in open(path):
        if line.startswith("v "):
            verts.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            faces.append([int(x) - 1 for x in line.split()[1:4]])
    return np.array(verts), np.array(faces)


def main(world, out, models=(0,)):
    world = Path(world)
    manifest = json.load(open(world / "streams.json"))
    rows = list(csv.DictReader(open(world / manifest["csv"])))
    classes = manifest["streams"][0]["states"]
    names = [f"{c}_{m}" for m in models for c in classes]
    fig = plt.figure(figsize=(3.2 * len(classes), 3.6 * len(models)))
    for k, name in enumerate(names):
        ax = fig.add_subplot(len(models), len(classes), k + 1, projection="3d")
        v, f = read_obj(world / "meshes" / f"{name}.obj")
        # Shade by the triangle normal's angle to a light direction.
        tri = v[f]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-12
        shade = 0.35 + 0.6 * np.clip(n @ np.array([0.4, -0.5, 0.75]), 0, 1)
        ax.add_collection3d(Poly3DCollection(tri, facecolors=np.c_[shade, shade, shade], edgecolor="none", alpha=0.55))
        mine = [r for r in rows if r["object"] == name]
        for task, colour in COLOURS.items():
            # upos is in object heights; back to metres to sit on the mesh.
            p = np.array([[float(r[f"upos_{a}"]) * float(r["size_z"]) for a in "xyz"] for r in mine if r["task"] == task])
            if len(p):
                ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=9, c=colour, label=task, depthshade=False)
        c = np.array([[float(r[f"coc_{a}"]) for a in "xyz"] for r in mine])
        ax.scatter(c[:, 0], c[:, 1], c[:, 2], s=2, c="k", depthshade=False)
        allp = np.vstack([v, c])
        centre = (allp.max(0) + allp.min(0)) / 2
        half = (allp.max(0) - allp.min(0)).max() / 2 + 0.04
        for setter, m in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
            setter(m - half, m + half)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=18, azim=-60)
        ax.set_title(f"{name} ({len(mine)} grasps)", fontsize=10)
        ax.set_xticks([]), ax.set_yticks([]), ax.set_zticks([])
    handles, labels = fig.axes[0].get_legend_handles_labels()
    seen = {}
    for ax in fig.axes:
        for h, l in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(l, h)
    fig.legend(seen.values(), seen.keys(), loc="lower center", ncol=4, fontsize=10, markerscale=2)
    fig.suptitle("latentbn grasp world: grasp positions (palm centres) by task; black: centres of contact")
    fig.tight_layout(rect=(0, 0.06, 1, 0.95))
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], tuple(int(m) for m in sys.argv[3].split(",")) if len(sys.argv) > 3 else (0, 5))
