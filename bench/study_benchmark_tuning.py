#!/usr/bin/env python3
"""Tuning probe for the robustness benchmark (investigation; not part of ``make bench``).

Run: ``.venv/bin/python bench/study_benchmark_tuning.py STUDY.json [processes]``

``STUDY.json``::

    {"controllers": {"lowq": {"q_diag": [3e3, 1, 1e3, 0.3, 10, 1]}},      # optional
     "candidates": [["ours", {"Q": [1e-8, 1e-2, 1e-8, 1e-2, 1e-8, 1e-2], "R": [1e-3, 1e-3, 1e-3]}],
                    ["lowq", {}]],
     "cases": [["angle_noise", "angle_noise", 0.002, 1, "rest"], ["model", "l1", 1.5, 0, "rest"]]}

Each candidate is (controller: a built-in name or one of ``controllers``, controller-node
overrides; estimator-node overrides as a JSON mapping); each case is (category, label, value,
seed, task) of :class:`brachiation_benchmark.spec.Case`. Every (candidate, case) is one
benchmark run (:func:`brachiation_benchmark.evaluate.run_case`, the full 15 s), in a pool of
``processes`` (default 2); one line per run: success, reasons, the largest angle error and rate
in the final window, settling time. The study behind the ``tuned`` filter is in
docs/benchmark.md ("Tuning for noise and mismatch").
"""
import os
import sys

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import json  # noqa: E402
from multiprocessing import Pool  # noqa: E402

from brachiation_benchmark import spec  # noqa: E402
from brachiation_benchmark.evaluate import run_case  # noqa: E402


def _run(job):
    (category, label, value, seed, task), controller, estimator = job
    case = spec.Case(category, label, value, seed, task, controller, 'probe',
                     filter_params=json.dumps(estimator))
    return job, run_case(case.as_dict())


def main(argv):
    study = json.loads(open(argv[0]).read())
    spec.CONTROLLERS.update(study.get('controllers', {}))  # the pool's forked workers see them
    jobs = [(tuple(case), controller, estimator) for controller, estimator in study['candidates']
            for case in study['cases']]
    with Pool(int(argv[1]) if len(argv) > 1 else 2) as pool:
        for (case, controller, estimator), r in pool.imap(_run, jobs):
            print(f"{controller} {json.dumps(estimator)} {' '.join(map(str, case))}: "
                  f"{'OK' if r['success'] else 'FAIL ' + ','.join(r['reasons'])}  "
                  f"max angle error {r['max_angle_error']}  max rate {r['max_rate']}  "
                  f"settling {r['settling_time']}", flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
