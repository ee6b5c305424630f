#!/usr/bin/env python3
"""Compares two batch.csv tables of `depthavoid simulate --batch` column by column, leaving out the
timing columns (measured wall clock: names with _us, _ms or wall); simulated times (time_s,
collision_time_s, hover_time_s) are compared, being outputs of the flight. Exit 0 when equal.

    python3 tests/tools/compare_batches.py A/batch.csv B/batch.csv
"""
import csv, sys

def timing(name):
    return '_us' in name or '_ms' in name or 'wall' in name

def main(a_path, b_path):
    with open(a_path) as fa, open(b_path) as fb:
        a, b = list(csv.DictReader(fa)), list(csv.DictReader(fb))
    cols = list(a[0].keys()) if a else []
    if cols != (list(b[0].keys()) if b else []):
        print('headers differ'); return 1
    if len(a) != len(b):
        print(f'row counts differ: {len(a)} vs {len(b)}'); return 1
    compared = [c for c in cols if not timing(c)]
    diffs = 0
    for i, (ra, rb) in enumerate(zip(a, b)):
        for c in compared:
            if ra[c] != rb[c]:
                diffs += 1
                print(f'row {i + 1} (seed {ra["seed"]}) column {c}: {ra[c]} vs {rb[c]}')
    print(f'{len(a)} rows, {len(compared)} columns compared ({", ".join(compared)}); '
          f'left out {[c for c in cols if timing(c)]}; {diffs} differing cells')
    return 1 if diffs else 0

sys.exit(main(sys.argv[1], sys.argv[2]))
