"""Stress run: the process-level tests, N rounds, beside K busy CPU loops; pass counts per test.

Run as ``python bench/stress.py [--rounds 5] [--busy 2]`` (``make stress ROUNDS=5 BUSY=2``);
this is a measurement of flakiness, not a test. Each round runs the process-level test files
(``--files``, default: graph, flight computer, recorder, replay, repair, faults, bad input)
in one ``pytest`` process, exactly as ``make test-system`` would, while ``--busy`` processes
spin at 100 % CPU (``while True: pass``, started before the first round and ended after the
last one, by their process ids). The outcome of every test in every round is read from
pytest's JUnit XML report. Prints a table of pass counts per test and the load average, and
writes ``bench/results/stress.json``. Exit status 0 if every test passed in every round.

No retries: a test that fails in one round is reported as such (fix its cause).
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
from pathlib import Path
import platform
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ElementTree

REPO = Path(__file__).resolve().parents[1]
RESULT_PATH = REPO / 'bench' / 'results' / 'stress.json'
DEFAULT_FILES = ('test/system/test_graph.py', 'test/system/test_flight_computer.py',
                 'test/system/test_recorder_node.py', 'test/system/test_replay.py',
                 'test/system/test_repair.py', 'test/system/test_faults.py',
                 'test/system/test_bad_input_processes.py')
BUSY_LOOP = 'while True:\n    pass\n'


def start_busy(count: int) -> list[subprocess.Popen]:
    """``count`` processes spinning at 100 % CPU."""
    return [subprocess.Popen([sys.executable, '-c', BUSY_LOOP], stdin=subprocess.DEVNULL,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            for _ in range(count)]


def stop_busy(procs: list[subprocess.Popen]) -> None:
    """End the busy processes this script started (by their own handles)."""
    for proc in procs:
        proc.kill()
    for proc in procs:
        proc.wait()


def outcomes(junit: Path) -> dict[str, str]:
    """Test id -> 'passed' | 'failed' | 'error' | 'skipped' from a JUnit XML report."""
    result = {}
    for case in ElementTree.parse(junit).getroot().iter('testcase'):
        name = f'{case.get("classname", "")}::{case.get("name", "")}'
        state = 'passed'
        for child in case:
            if child.tag in ('failure', 'error', 'skipped'):
                state = 'failed' if child.tag == 'failure' else child.tag
        result[name] = state
    return result


def run_round(files: list[str], junit: Path, log: Path) -> tuple[int, float]:
    """One pytest run of the files; returns its exit status and wall time (s)."""
    t0 = time.monotonic()
    with open(log, 'wb') as out:
        code = subprocess.call([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                                f'--junitxml={junit}', *files], cwd=REPO, stdout=out,
                               stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    return code, time.monotonic() - t0


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rounds', type=int, default=5, help='rounds (default 5)')
    parser.add_argument('--busy', type=int, default=2,
                        help='busy CPU loops beside the tests (default 2)')
    parser.add_argument('--files', nargs='+', default=list(DEFAULT_FILES),
                        help='test files of a round')
    parser.add_argument('--out', default=str(RESULT_PATH))
    args = parser.parse_args(argv)
    if args.rounds < 1 or args.busy < 0:
        parser.error('--rounds must be >= 1 and --busy >= 0')
    work = Path(tempfile.mkdtemp(prefix='stress-'))
    counts: dict[str, dict[str, int]] = {}
    rounds = []
    busy = start_busy(args.busy)
    try:
        for k in range(1, args.rounds + 1):
            junit, log = work / f'round{k}.xml', work / f'round{k}.log'
            code, wall = run_round(args.files, junit, log)
            got = outcomes(junit) if junit.is_file() else {}
            for name, state in got.items():
                tally = counts.setdefault(name, {'passed': 0, 'failed': 0, 'error': 0,
                                                 'skipped': 0})
                tally[state] += 1
            failed = sorted(n for n, s in got.items() if s in ('failed', 'error'))
            rounds.append({'round': k, 'exit': code, 'wall_s': round(wall, 1),
                           'load_avg_1min': round(os.getloadavg()[0], 2), 'failed': failed,
                           'log': str(log)})
            print(f'round {k}/{args.rounds}: exit {code}, {wall:.0f} s, load '
                  f'{os.getloadavg()[0]:.1f}, {len(got) - len(failed)}/{len(got)} passed'
                  + (f' (failed: {", ".join(failed)})' if failed else ''), flush=True)
    finally:
        stop_busy(busy)
    print(f'\n| test | passed / {args.rounds} |\n|---|---|')
    for name in sorted(counts):
        print(f'| `{name}` | {counts[name]["passed"]} |')
    clean = all(r['exit'] == 0 for r in rounds) and all(
        c['passed'] + c['skipped'] == args.rounds for c in counts.values())
    result = {'date': datetime.datetime.now().isoformat(timespec='seconds'),
              'machine': f'{platform.node()} ({os.cpu_count()} cores, {platform.machine()})',
              'rounds': args.rounds, 'busy_loops': args.busy, 'files': args.files,
              'every_round_passed': clean, 'per_test': counts, 'per_round': rounds}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + '\n')
    print(f'\nwrote {args.out}; logs in {work}')
    return 0 if clean else 1


if __name__ == '__main__':
    sys.exit(main())
