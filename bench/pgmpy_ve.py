"""pgmpy's VariableElimination on random queries (the peer of bench/jtree_throughput.rs).

    python bench/pgmpy_ve.py NET COUNT OUT_DIR

NET is a network in tests/fixtures/bif (CPT rows rescaled to sum to 1, as latentbn reads them).
Evidence: 3 variables observed at their values in a forward sample (so it is possible), target
one other variable. Writes OUT_DIR/NET_queries.jsonl (latentbn's batch format) and
OUT_DIR/NET_answers.jsonl (pgmpy's marginals), prints one JSON line with pgmpy's time.
"""
import gzip
import json
import os
import random
import sys
import time
import warnings

warnings.simplefilter("ignore")
from pgmpy.inference import VariableElimination  # noqa: E402
from pgmpy.readwrite import BIFReader  # noqa: E402
from pgmpy.sampling import BayesianModelSampling  # noqa: E402

name, count, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
here = os.path.dirname(os.path.abspath(__file__))
with gzip.open(os.path.join(here, "..", "tests", "fixtures", "bif", f"{name}.bif.gz"), "rt") as f:
    model = BIFReader(string=f.read()).get_model()
for cpd in model.get_cpds():
    cpd.normalize()
samples = BayesianModelSampling(model).forward_sample(size=count, seed=3, show_progress=False)
rng = random.Random(5)
nodes = list(model.nodes())
queries = []
for i in range(count):
    ev_vars = rng.sample(nodes, 3)
    evidence = {v: str(samples.iloc[i][v]) for v in ev_vars}
    target = rng.choice([v for v in nodes if v not in evidence])
    queries.append({"evidence": evidence, "targets": [target]})
ve = VariableElimination(model)
answers = []
t = time.perf_counter()
for q in queries:
    phi = ve.query(q["targets"], evidence=q["evidence"], show_progress=False)
    answers.append({q["targets"][0]: {s: float(p) for s, p in zip(phi.state_names[q["targets"][0]], phi.values)}})
seconds = time.perf_counter() - t
with open(os.path.join(out, f"{name}_queries.jsonl"), "w") as f:
    f.writelines(json.dumps(q) + "\n" for q in queries)
with open(os.path.join(out, f"{name}_answers.jsonl"), "w") as f:
    f.writelines(json.dumps(a) + "\n" for a in answers)
print(json.dumps({"net": name, "queries": count, "seconds": seconds, "per_query_s": seconds / count}))
