#!/usr/bin/env python3
"""BENCHMARKS.md's current-figures table, and every number the other pages quote, from one
file: bench/current.json (one entry per fact). The table goes between BENCHMARKS.md's
`<!-- current:begin -->` and `<!-- current:end -->`; a fact's `value` replaces the text of each
`<!-- fact:ID -->…<!-- /fact -->` span in README.md, RELIABILITY.md and docs/*.md, so that no two
pages give two numbers for one fact (tests/docs.rs fails on a span that disagrees).

Usage: python3 bench/current.py [--check]   (--check: change nothing, exit 1 if a page is stale)
"""

import glob
import json
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SPAN = re.compile(r"<!-- fact:([a-z0-9_]+) -->(.*?)<!-- /fact -->", re.S)
BEGIN, END = "<!-- current:begin -->", "<!-- current:end -->"


def load():
    with open(os.path.join(ROOT, "bench", "current.json")) as f:
        facts = json.load(f)["facts"]
    ids = [f["id"] for f in facts]
    dup = {i for i in ids if ids.count(i) > 1}
    if dup:
        sys.exit(f"bench/current.json: facts named twice: {', '.join(sorted(dup))}")
    return facts


def cell(text):
    return text.replace("|", "\\|").replace("\n", " ") if text else "—"


def machine(fact):
    """The machine's speed that day: the 20-million-step Python loop, in seconds."""
    return f"{fact['python_s']} s" if fact.get("python_s") else "not measured"


def table(facts):
    lines = [
        "| what | ours | peer | date, commit | machine (Python loop) | command |",
        "|---|---|---|---|---|---|",
    ]
    for f in facts:
        ours = f"**{f['value']}**" + (f" ({f['detail']})" if f.get("detail") else "")
        lines.append(
            f"| {cell(f['what'])} | {cell(ours)} | {cell(f.get('peer'))} | "
            f"{f['date']}, {f['commit']} | {machine(f)} | {cell(f['command'])} |"
        )
    return "\n".join(lines)


def pages():
    names = ["README.md", "RELIABILITY.md", "BENCHMARKS.md"]
    names += sorted(os.path.relpath(p, ROOT) for p in glob.glob(os.path.join(ROOT, "docs", "*.md")))
    return names


def regenerate(facts):
    """Each page's new text, by name, for the pages that change."""
    by_id = {f["id"]: f["value"] for f in facts}
    changed = {}
    for name in pages():
        path = os.path.join(ROOT, name)
        with open(path) as fh:
            text = fh.read()

        def value(m, name=name):
            if m.group(1) not in by_id:
                sys.exit(f"{name}: a span names the unknown fact '{m.group(1)}'")
            return f"<!-- fact:{m.group(1)} -->{by_id[m.group(1)]}<!-- /fact -->"

        new = SPAN.sub(value, text)
        if name == "BENCHMARKS.md":
            a, b = new.find(BEGIN), new.find(END)
            if a < 0 or b < a:
                sys.exit(f"BENCHMARKS.md: no '{BEGIN}' … '{END}' block")
            new = new[: a + len(BEGIN)] + "\n" + table(facts) + "\n" + new[b:]
        if new != text:
            changed[name] = new
    return changed


def main():
    check = "--check" in sys.argv[1:]
    changed = regenerate(load())
    for name, text in changed.items():
        if check:
            print(f"{name}: stale (run python3 bench/current.py)")
        else:
            tmp = os.path.join(ROOT, name + ".tmp")
            with open(tmp, "w") as fh:
                fh.write(text)
            os.replace(tmp, os.path.join(ROOT, name))
            print(f"{name}: updated")
    sys.exit(1 if check and changed else 0)


if __name__ == "__main__":
    main()
