"""Read-modify-write of ``bench/results.json``, so that several benches contribute their own keys."""
import json
import os
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / 'results.json'


def merge_results(updates: dict, path: Path = RESULTS) -> dict:
    """Merge ``updates`` into the JSON object at ``path`` (created if absent); return the whole.

    Keys of other benches are kept. The file is replaced atomically (write to a temporary file in
    the same directory, then rename), so a bench interrupted mid-write leaves the old file intact.
    """
    path = Path(path)
    try:
        results = json.loads(path.read_text())
    except FileNotFoundError:
        results = {}
    results.update(updates)
    tmp = path.with_suffix('.json.tmp')
    tmp.write_text(json.dumps(results, indent=2, sort_keys=True) + '\n')
    os.replace(tmp, path)
    return results
