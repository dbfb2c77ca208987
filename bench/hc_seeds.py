"""pgmpy's hill climbing with BIC on a forward sample of a standard network (issue 28, item 7):
the peer of `latentbn bn learn` across networks and seeds.

    python bench/hc_seeds.py NET OUT_DIR [ROWS] [SAMPLE_SEED]

NET is a BIF under tests/fixtures/bif/ (alarm, child, insurance, hailfinder, …). Writes
OUT_DIR/NET_ROWS_SAMPLESEED.csv (the sample, once) and prints one JSON line with pgmpy's search time, the
BIC of its DAG and its edge count. pgmpy's tie order follows Python's hash seed: run it under
PYTHONHASHSEED=0…4 for its five seeds (`bench/hc_seeds.sh` runs both sides).
"""
import gzip
import json
import os
import sys
import time
import warnings

warnings.simplefilter("ignore")
from pgmpy.estimators import BIC, HillClimbSearch  # noqa: E402
from pgmpy.readwrite import BIFReader  # noqa: E402
from pgmpy.sampling import BayesianModelSampling  # noqa: E402

net, out = sys.argv[1], sys.argv[2]
rows = int(sys.argv[3]) if len(sys.argv) > 3 else 5000
seed = int(sys.argv[4]) if len(sys.argv) > 4 else 0
here = os.path.dirname(os.path.abspath(__file__))
csv = os.path.join(out, f"{net}_{rows}_{seed}.csv")
if os.path.exists(csv):
    import pandas as pd

    data = pd.read_csv(csv, dtype=str, keep_default_na=False)
else:
    with gzip.open(os.path.join(here, "..", "tests", "fixtures", "bif", f"{net}.bif.gz"), "rt") as f:
        model = BIFReader(string=f.read()).get_model()
    for cpd in model.get_cpds():
        cpd.normalize()
    data = BayesianModelSampling(model).forward_sample(size=rows, seed=seed, show_progress=False)
    data = data.astype(str)
    data.to_csv(csv, index=False)
t = time.perf_counter()
dag = HillClimbSearch(data).estimate(scoring_method=BIC(data), tabu_length=100, epsilon=1e-4,
                                     max_iter=1_000_000, show_progress=False)
seconds = time.perf_counter() - t
print(json.dumps({"seconds": seconds, "bic": float(BIC(data).score(dag)), "edges": len(dag.edges())}))
