"""``brachiation-reproduce --out DIR``: every experiment of the paper, and its Tables 1-3.

Runs the 8 setpoint scenarios (Table 1 and, from the same runs, the estimation accuracy of
Table 3) and the inertia study (Table 2) through ``brachiation-run``'s pipeline (real nodes over
DDS, recorded bags, analysis from the bags), then writes ``DIR/report.md`` with our numbers beside
the paper's and the figures of every run (``DIR/<scenario>/states.png``, ``estimation.png``).
``--reuse`` keeps the runs whose ``metrics.json`` already exists (to regenerate only the report).
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from brachiation_common.cli import command_parser
from brachiation_common.executors import EXECUTOR_KINDS
from brachiation_model.paper import STATES, TABLE_1, TABLE_2, TABLE_3
from brachiation_experiments.run import RunError, find_scenario, run_scenario
from brachiation_experiments.scenario import ScenarioError, load_scenario

SETPOINT_RUNS = [f'setpoint_{k}' for k in range(1, 9)]
INERTIA_RUNS = [f'inertia_{pct:02d}' for pct in range(0, 70, 10)]
# Conditions not tuned for: hanging start, random setpoints, 500 Hz, noise, perturbed plants.
ROBUSTNESS_RUNS = ['robust_mass30', 'robust_inertia60', 'hanging_start_noisy']
ALL_RUNS = SETPOINT_RUNS + INERTIA_RUNS + ROBUSTNESS_RUNS


def _fmt(value) -> str:
    return 'n/a' if value is None else f'{value:.2e}'


def _table(title: str, header: str, rows: list[tuple[str, list, tuple]]) -> list[str]:
    """Markdown table: each cell 'ours (paper)'."""
    lines = [f'### {title}', '', f'| {header} | ' + ' | '.join(STATES) + ' |',
             '|---|' + '---|' * len(STATES)]
    for label, ours, paper in rows:
        cells = [f'{_fmt(o)} ({p:.2g})' for o, p in zip(ours, paper)]
        lines.append(f'| {label} | ' + ' | '.join(cells) + ' |')
    return lines + ['']


def _summary(metrics: dict) -> str:
    settling = ', '.join('—' if s is None else f'{s:.2f}' for s in metrics['settling_time_s'])
    steady = max(metrics['rmse_steady'][i] for i in (0, 2, 4))
    riccati = metrics.get('riccati') or {}
    return (f"| {metrics['scenario']} | {steady:.1e} | {settling} | "
            f"{metrics['chatter_fraction'] * 100:.2f} | "
            f"{metrics['u_peak'][0]:.0f}, {metrics['u_peak'][1]:.0f} | "
            f"{'yes' if metrics['unactuated_converged'] else 'no'} | "
            f"{riccati.get('failures', 'n/a')} | {riccati.get('solve_time_us_p50', 0):.0f} |")


def write_report(out_dir: Path, results: dict[str, dict], elapsed: float) -> Path:
    """``out_dir/report.md`` from the metrics of the runs (missing runs are left out)."""
    lines = ['# Reproduction of the paper\'s experiments', '',
             'Every number below comes from a recorded bag of a closed-loop run of the three '
             'nodes over DDS (lockstep, Ts = 1 ms, noise-free unless said), analysed by '
             '`brachiation-analyze`. Each cell: **ours (paper)**. Regenerate with '
             '`brachiation-reproduce --out DIR` (or `make reproduce`).', '',
             f'Total wall time of this reproduction: {elapsed / 60:.1f} min.', '']
    table1 = [(f'setpoint {k}', results[f'setpoint_{k}']['rmse'], TABLE_1[k])
              for k in range(1, 9) if f'setpoint_{k}' in results]
    lines += _table('Table 1: tracking RMSE over the whole 40 s run, exact model',
                    'run', table1)
    steady1 = [(f'setpoint {k}', results[f'setpoint_{k}']['rmse_steady'], TABLE_1[k])
               for k in range(1, 9) if f'setpoint_{k}' in results]
    lines += _table('Table 1b: steady-state RMSE (last 10 s of each setpoint segment)',
                    'run', steady1)
    table2 = [(f'+{pct} %', results[f'inertia_{pct:02d}']['rmse'], TABLE_2[pct])
              for pct in range(0, 70, 10) if f'inertia_{pct:02d}' in results]
    lines += _table('Table 2: RMSE with the plant\'s I1, I2, I3 changed by Δa % '
                    '(controller and estimator keep the nominal model; setpoint 3)', 'Δa', table2)
    table3 = [(f'setpoint {k}', results[f'setpoint_{k}']['estimation_rmse'], TABLE_3[k])
              for k in range(1, 9) if f'setpoint_{k}' in results
              and results[f'setpoint_{k}']['estimation_rmse'] is not None]
    lines += _table('Table 3: RMSE of the H∞ Kalman filter estimate vs the true state',
                    'run', table3)
    lines += ['### Per run', '',
              '| run | steady angle RMSE max [rad] | settling per segment [s] | chatter [% ticks] '
              '| u peak [N·m] | unactuated converged | Riccati failures | solve p50 [µs] |',
              '|---|---|---|---|---|---|---|---|']
    lines += [_summary(results[name]) for name in ALL_RUNS if name in results]
    lines += ['', '### Figures', '']
    for name in ALL_RUNS:
        if name in results:
            lines.append(f'- {name}: [states]({name}/states.png), '
                         f'[estimation]({name}/estimation.png), [report]({name}/report.md)')
    path = out_dir / 'report.md'
    path.write_text('\n'.join(lines) + '\n')
    return path


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``brachiation-reproduce``."""
    parser = command_parser('brachiation-reproduce', __doc__, [
        ('brachiation-reproduce --out out/reproduce', 'all paper experiments (make reproduce)'),
        ('brachiation-reproduce --out out/reproduce --only inertia', 'Table 2 only')])
    parser.add_argument('--out', required=True, type=Path, help='output directory')
    parser.add_argument('--only', choices=['setpoints', 'inertia', 'robustness'],
                        help='run one study only')
    parser.add_argument('--reuse', action='store_true',
                        help='keep runs whose metrics.json exists; rebuild the report')
    parser.add_argument('--executor', choices=EXECUTOR_KINDS, default='events')
    parser.add_argument('--duration', type=float, help='override every run\'s duration [s]')
    args = parser.parse_args(argv)
    names = {'setpoints': SETPOINT_RUNS, 'inertia': INERTIA_RUNS,
             'robustness': ROBUSTNESS_RUNS}.get(args.only, ALL_RUNS)
    started = time.monotonic()
    results: dict[str, dict] = {}
    args.out.mkdir(parents=True, exist_ok=True)
    if args.reuse:  # the report covers every finished run, also those of other --only calls
        for name in ALL_RUNS:
            if (args.out / name / 'metrics.json').is_file() and name not in names:
                results[name] = json.loads((args.out / name / 'metrics.json').read_text())
    for index, name in enumerate(names, 1):
        run_dir = args.out / name
        metrics_path = run_dir / 'metrics.json'
        if args.reuse and metrics_path.is_file():
            results[name] = json.loads(metrics_path.read_text())
            continue
        print(f'[{index}/{len(names)}] {name}', flush=True)
        try:
            scenario = load_scenario(find_scenario(name))
            if args.duration:
                scenario = scenario.with_changes(duration=args.duration)
            results[name] = run_scenario(scenario, run_dir, progress=False,
                                         executor_kind=args.executor).metrics
        except (ScenarioError, RunError) as error:
            print(f'brachiation-reproduce: {name}: {error}', file=sys.stderr)
            return 2
    report = write_report(args.out, results, time.monotonic() - started)
    print(f'wrote {report}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
