"""pgmpy's hill climbing with BIC on rows sampled from ALARM (the peer of `latentbn bn learn`),
for BENCHMARKS.md.

    python bench/pgmpy_hc.py OUT_DIR [ROWS] [SEED]

Writes OUT_DIR/alarm_true.bif (CPT rows rescaled to sum to 1), OUT_DIR/alarm_<ROWS>.csv (a
forward sample), and OUT_DIR/pgmpy_hc.bif (pgmpy's learned structure with MLE parameters);
prints one JSON line with pgmpy's search time and BIC. `bench/run_bn.sh` runs both sides.
"""
import gzip
import json
import os
import sys
import time
import warnings

warnings.simplefilter("ignore")
from pgmpy.estimators import BIC, HillClimbSearch  # noqa: E402
from pgmpy.models import DiscreteBayesianNetwork  # noqa: E402
from pgmpy.readwrite import BIFReader, BIFWriter  # noqa: E402
from pgmpy.sampling import BayesianModelSampling  # noqa: E402

out = sys.argv[1]
rows = int(sys.argv[2]) if len(sys.argv) > 2 else 5000
seed = int(sys.argv[3]) if len(sys.argv) > 3 else 0
here = os.path.dirname(os.path.abspath(__file__))
with gzip.open(os.path.join(here, "..", "tests", "fixtures", "bif", "alarm.bif.gz"), "rt") as f:
    model = BIFReader(string=f.read()).get_model()
for cpd in model.get_cpds():
    cpd.normalize()
BIFWriter(model).write_bif(os.path.join(out, "alarm_true.bif"))
data = BayesianModelSampling(model).forward_sample(size=rows, seed=seed, show_progress=False)
data.to_csv(os.path.join(out, f"alarm_{rows}.csv"), index=False)
data = data.astype(str)
t = time.perf_counter()
dag = HillClimbSearch(data).estimate(scoring_method=BIC(data), tabu_length=100, epsilon=1e-4,
                                     max_iter=1_000_000, show_progress=False)
seconds = time.perf_counter() - t
learned = DiscreteBayesianNetwork(dag.edges())
learned.add_nodes_from(data.columns)
learned.fit(data)
BIFWriter(learned).write_bif(os.path.join(out, "pgmpy_hc.bif"))
print(json.dumps({"seconds": seconds, "bic": float(BIC(data).score(learned)), "edges": len(dag.edges())}))
