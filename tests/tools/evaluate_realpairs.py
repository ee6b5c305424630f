#!/usr/bin/env python3
"""Runs `depthavoid evaluate` on every stereo pair folder under the given directories and writes a
Markdown table of the corridor decisions against ground truth, both corridor models (docs/evaluate.md).

    python3 tests/tools/evaluate_realpairs.py [--cli build/release/depthavoid] [--out DIR]
        [--step 8] PAIRS_DIR_OR_PAIR_FOLDER...

A pair folder holds left.png, right.png (rectified), gt_disp.pfm (ground-truth disparity of the left
image, px) and calib.txt (Middlebury style: cam0, doffs, baseline in mm, width, height); others are
listed as skipped. meta.json, when present, gives the scene class (indoor / outdoor).

The corridor is scaled to each scene, since the scenes' depths range from 2 m (a playroom) to 15 m
(a street) whatever their class (ETH3D's outdoor scenes are mostly 2-5 m deep):
  tau    = the median ground-truth depth, b*f / (median disparity + doffs): about half of the measured
           scene lies within the decision distance, so that blocked and free corridors both occur;
  r      = tau / 20, the paper's ratio (r = 1.5 m at tau = 30 m);
  corridor.near_distance_m (z_near) = tau / 2 (at least 1.25 * r * f / (H / 2), at most 0.9 tau): the z_near cross-section then
           has a radius of f * r / z_near = 0.1 f px. These cameras are narrow (half-heights of
           0.14 f to 0.45 f; the paper's 50 degrees is 0.47 f), so the default config's ratio
           (5 m of 30 m, a 0.3 f radius) would let no corridor fit into the image at all;
  matcher.num_disparities = the largest ground-truth disparity rounded up to 16 px, the scene's
           range as benchmarks give it to a matcher (Middlebury's ndisp), so that near objects are
           matched and the blind band is no wider than it needs to be.
  stages.sky.enabled = on only where meta.json says the scene has sky (has_sky): indoors the rule would
           take a bright, textureless wall or floor for sky (examples/config/motorcycle.yaml).
Everything else is the default config (depthavoid config). --tau-quantile, --radius-ratio and
--near-ratio change the scaling; --set KEY=VALUE (repeatable, e.g. --set stages.speck.enabled=0,
--set stages.speck.rule=paper, --set stages.sky.rule=edge_bounded) sets any other config key, and
overrides the per-pair keys above.

table.md also has the depth images against the ground truth (the command's raw_depth and the safe
model's cleaned_depth): density and bad pixels (|d - d_gt| > 1 px, as a share of the ground-truth
pixels), the pixels speck removal set invalid, and the pixels the sky rule set, those on ground
truth and the false sky among them (ground truth > 1 px of disparity).

Writes, under --out (default evaluate_realpairs/): one folder per pair with the command's outputs and
the config it used, and table.md.
"""
import argparse, array, csv, json, math, os, subprocess, sys


def read_pfm(path):
    with open(path, 'rb') as f:
        kind = f.readline().strip()
        if kind != b'Pf':
            raise ValueError(f'{path}: not a grayscale PFM')
        dims = f.readline().split()
        while not dims or dims[0].startswith(b'#'):
            dims = f.readline().split()
        w, h = int(dims[0]), int(dims[1])
        scale = float(f.readline())
        values = array.array('f')
        values.frombytes(f.read(4 * w * h))
        if scale > 0 and sys.byteorder == 'little' or scale < 0 and sys.byteorder == 'big':
            values.byteswap()
        return w, h, values


def read_calib(path):
    calib = {}
    for line in open(path):
        if '=' in line:
            key, value = line.split('=', 1)
            calib[key.strip()] = value.strip()
    cam0 = calib['cam0'].strip('[]').replace(';', ' ').split()
    return {'f': float(cam0[0]), 'cy': float(cam0[5]), 'doffs': float(calib.get('doffs', 0)),
            'baseline_m': float(calib['baseline']) / 1000.0, 'height': int(calib['height'])}


def ground_truth_range(values, calib, q):
    """The q-quantile of the ground-truth depth (m; that of the (1 - q)-quantile of the disparity)
    and the largest ground-truth disparity (px); None when there is no ground truth."""
    valid = sorted(v for v in values if v > 0 and math.isfinite(v))
    if not valid:
        return None
    d = valid[min(len(valid) - 1, int((1 - q) * len(valid)))]
    return calib['baseline_m'] * calib['f'] / (d + calib['doffs']), valid[-1]


def corridor_for(calib, z_tau, a):
    tau = round(z_tau, 1)
    r = round(tau * a.radius_ratio, 2)
    z_near = round(max(tau * a.near_ratio, 1.25 * r * calib['f'] / (calib['height'] / 2)), 2)
    return tau, r, min(z_near, round(0.9 * tau, 2))


def config_yaml(tree, indent=0):
    lines = []
    for key, value in tree.items():
        if isinstance(value, dict):
            lines.append(' ' * indent + f'{key}:')
            lines.append(config_yaml(value, indent + 2))
        else:
            lines.append(' ' * indent + f'{key}: {value}')
    return '\n'.join(lines)


def set_key(tree, dotted, value):
    *path, last = dotted.split('.')
    for p in path:
        tree = tree.setdefault(p, {})
    tree[last] = value


def pct(n, d):
    return '–' if not d else f'{100 * n / d:.1f}%'


def pair_folders(roots):
    for root in roots:
        candidates = [root] if os.path.isfile(os.path.join(root, 'left.png')) else [
            os.path.join(root, d) for d in sorted(os.listdir(root)) if os.path.isdir(os.path.join(root, d))]
        for folder in candidates:
            missing = [n for n in ('left.png', 'right.png', 'gt_disp.pfm', 'calib.txt')
                       if not os.path.isfile(os.path.join(folder, n))]
            yield root, folder, missing


def fmt_recall(m):
    return '–' if m['recall'] is None else f"{m['recall']:.2f}"


def total(rows, model):
    """The counts of one model summed over rows."""
    t = {k: 0 for k in ('free', 'false_free', 'free_unjudged', 'missed', 'library_free', 'missed_unseen_near',
                        'false_free_near_tau', 'obstacle_near_tau')}
    t['missed_by_cause'], t['false_free_by_cause'] = {}, {}
    for row in rows:
        m = next(x for x in row[7]['models'] if x['model'] == model)
        for k in t:
            if isinstance(t[k], dict):
                for cause, v in m[k].items():
                    t[k][cause] = t[k].get(cause, 0) + v
            else:
                t[k] += m[k]
    return t


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('roots', nargs='+')
    p.add_argument('--cli', default=os.path.join(os.path.dirname(__file__), '../../build/release/depthavoid'))
    p.add_argument('--out', default='evaluate_realpairs')
    p.add_argument('--step', type=int, default=8)
    p.add_argument('--tau-quantile', type=float, default=0.5, help='tau = this quantile of the GT depth')
    p.add_argument('--radius-ratio', type=float, default=0.05, help='r = this times tau')
    p.add_argument('--near-ratio', type=float, default=0.5, help='z_near = this times tau (or the fit bound)')
    p.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                   help='a config key for every pair (dotted, e.g. stages.speck.enabled=0); repeatable')
    p.add_argument('--gt-depth', action='store_true',
                   help='give the library the ground truth as its depth image instead of matching the pair '
                        '(what the corridor rule itself costs, without the matcher)')
    a = p.parse_args()
    os.makedirs(a.out, exist_ok=True)
    rows, skipped = [], []
    for root, folder, missing in pair_folders(a.roots):
        name = os.path.basename(os.path.normpath(folder))
        if missing:
            skipped.append((name, 'no ' + ', '.join(missing)))
            continue
        calib = read_calib(os.path.join(folder, 'calib.txt'))
        _, _, gt = read_pfm(os.path.join(folder, 'gt_disp.pfm'))
        gt_range = ground_truth_range(gt, calib, a.tau_quantile)
        if gt_range is None:
            skipped.append((name, 'no ground truth'))
            continue
        tau, r, z_near = corridor_for(calib, gt_range[0], a)
        num_disparities = 16 * math.ceil((gt_range[1] + 1) / 16)
        scene, has_sky = '–', False
        if os.path.isfile(os.path.join(folder, 'meta.json')):
            meta = json.load(open(os.path.join(folder, 'meta.json')))
            scene, has_sky = meta.get('scene_class', '–'), bool(meta.get('has_sky', False))
        out = os.path.join(a.out, name)
        os.makedirs(out, exist_ok=True)
        config = os.path.join(out, 'config.yaml')
        tree = {'corridor': {'near_distance_m': z_near}, 'stages': {'sky': {'enabled': int(has_sky)}},
                'matcher': {'num_disparities': num_disparities}}
        for kv in a.set:
            key, _, value = kv.partition('=')
            set_key(tree, key.strip(), value.strip())
        with open(config, 'w') as f:
            f.write(config_yaml(tree) + '\n')
        gt_path = os.path.join(folder, 'gt_disp.pfm')
        source = ['--depth', gt_path] if a.gt_depth else ['--right', os.path.join(folder, 'right.png')]
        cmd = [a.cli, 'evaluate', '--left', os.path.join(folder, 'left.png')] + source + [
               '--gt', gt_path, '--calib', os.path.join(folder, 'calib.txt'), '--config', config, '--tau', str(tau),
               '--radius', str(r), '--step', str(a.step), '--model', 'both', '--out', out]
        run = subprocess.run(cmd, capture_output=True, text=True)
        if run.returncode != 0:
            skipped.append((name, run.stderr.strip().splitlines()[-1] if run.stderr.strip() else f'exit {run.returncode}'))
            continue
        print(f'{name}: tau {tau} m, r {r} m, z_near {z_near} m', file=sys.stderr)
        print(run.stdout, file=sys.stderr)
        e = json.load(open(os.path.join(out, 'evaluation.json')))
        with open(os.path.join(out, 'rays.csv')) as f:
            rays = list(csv.DictReader(f))
        for m in ('safe', 'paper'):
            near_tau = sum(1 for ray in rays if ray[f'{m}_outcome'] == 'false_free'
                           and float(ray['gt_obstacle_m']) >= 0.9 * tau)
            near_obstacle = sum(1 for ray in rays if ray[f'{m}_outcome'] == 'missed' and ray[f'{m}_cause'] == 'obstacle'
                                and float(ray[f'{m}_obstacle_m']) >= 0.9 * tau)
            model = next(x for x in e['models'] if x['model'] == m)
            model['false_free_near_tau'], model['obstacle_near_tau'] = near_tau, near_obstacle
        rows.append((root, name, scene, has_sky, tau, r, z_near, e))

    models = ['safe', 'paper']
    lines = ['| pair | class | GT px | τ (m) | r (m) | z_near (m) | rays | GT blocked | GT free+obs | '
             + ' | '.join(f'{m}: free / false free / unjudged free / recall' for m in models) + ' |',
             '|---|---|---|---|---|---|---|---|---|' + '---|' * len(models)]
    for root, name, scene, sky, tau, r, z_near, e in rows:
        by_model = {m['model']: m for m in e['models']}
        first = e['models'][0]
        cells = [f"{by_model[m]['free']} / {by_model[m]['false_free']} / {by_model[m]['free_unjudged']} / "
                 f"{fmt_recall(by_model[m])}" for m in models]
        lines.append(f"| {name} | {scene}{' (sky)' if sky else ''} | {100 * e['ground_truth']['fraction']:.0f}% | "
                     f"{tau} | {r} | {z_near} | {first['rays']} | {first['truth_blocked']} | "
                     f"{first['truth_free_observable']} | " + ' | '.join(cells) + ' |')
    # Totals per directory given (when there are several) and over all.
    def label(root):  # a directory below the current one by its relative path, another by its name
        rel = os.path.relpath(root)
        return os.path.basename(os.path.normpath(root)) if rel.startswith('..') else rel

    groups = [(f'total of {label(root)}', [x for x in rows if x[0] == root]) for root in a.roots] if len(a.roots) > 1 else []
    groups = [g for g in groups if g[1]] + [('total', rows)]
    summaries = []
    for name, group in groups:
        gt = {k: sum(x[7]['models'][0][k] for x in group) for k in ('rays', 'truth_blocked', 'truth_free_observable')}
        totals = {m: total(group, m) for m in models}
        cells = []
        for m in models:
            t = totals[m]
            recall = t['free'] / gt['truth_free_observable'] if gt['truth_free_observable'] else None
            cells.append(f"**{t['free']} / {t['false_free']} / {t['free_unjudged']} / "
                         f"{'–' if recall is None else f'{recall:.2f}'}**")
        lines.append(f"| **{name} ({len(group)} pair{'s' if len(group) > 1 else ''})** | | | | | | **{gt['rays']}** | **{gt['truth_blocked']}** | "
                     f"**{gt['truth_free_observable']}** | " + ' | '.join(cells) + ' |')
        summaries.append((name, totals))
    for name, totals in summaries:
        lines.append('')
        lines.append(f'{name[0].upper() + name[1:]}:')
        for m in models:
            t = totals[m]
            missed = ', '.join(f'{k} {v}' for k, v in sorted(t['missed_by_cause'].items(), key=lambda kv: -kv[1]))
            if t['missed_by_cause'].get('obstacle'):
                missed += f" (of the obstacles, {t['obstacle_near_tau']} found at 0.9 τ or farther)"
            ff = ', '.join(f'{k} {v}' for k, v in sorted(t['false_free_by_cause'].items(), key=lambda kv: -kv[1]))
            near = f" (unseen on the z_near slice: {t['missed_unseen_near']})" if m == 'safe' else ''
            lines.append(f"- {m}: {t['missed']} missed by cause: {missed or 'none'}{near}; "
                         f"{t['false_free']} false free by cause: {ff or 'none'} "
                         f"({t['false_free_near_tau']} of them with the obstacle at 0.9 τ or farther).")
    causes = ['invalid', 'blind_columns', 'specks', 'leaves_image', 'coverage_bound', 'obstacle']
    lines.append('')
    lines.append('| pair | safe: missed | ' + ' | '.join(causes) + ' (≥ 0.9 τ) | unseen at z_near | '
                 'false free (obstacle < 0.9 τ) |')
    lines.append('|---|---|' + '---|' * (len(causes) + 2))
    for root, name, scene, sky, tau, r, z_near, e in rows:
        mm = next(x for x in e['models'] if x['model'] == 'safe')
        if mm['missed'] == 0 and mm['false_free'] == 0:
            continue
        lines.append(f"| {name} | {mm['missed']} | " + ' | '.join(str(mm['missed_by_cause'].get(c, 0)) for c in causes)
                     + f" ({mm['obstacle_near_tau']}) | {mm['missed_unseen_near']} | "
                     f"{mm['false_free']} ({mm['false_free'] - mm['false_free_near_tau']}) |")
    # The depth images against the ground truth: the frame's and the safe model's cleaned one.
    lines.append('')
    lines.append('| pair | GT px | raw: density / bad | cleaned: density / bad | specks removed | sky px | '
                 'sky on GT | false sky (GT > 1 px) |')
    lines.append('|---|---|---|---|---|---|---|---|')
    keys = ('ground_truth_pixels', 'valid', 'bad', 'sky_pixels', 'sky_on_ground_truth', 'false_sky')

    def depth_cells(group):
        raw = {k: sum(x[7]['raw_depth'].get(k, 0) for x in group) for k in keys}
        safe = [next(m for m in x[7]['models'] if m['model'] == 'safe') for x in group]
        cl = {k: sum(m['cleaned_depth'].get(k, 0) for m in safe) for k in keys}
        specks = sum(m['specks_removed'] for m in safe)
        gt = raw['ground_truth_pixels']
        return (f"{gt} | {pct(raw['valid'], gt)} / {pct(raw['bad'], gt)} | {pct(cl['valid'], gt)} / "
                f"{pct(cl['bad'], gt)} | {specks} | {cl['sky_pixels']} | {cl['sky_on_ground_truth']} | "
                f"{cl['false_sky']}")

    for row in rows:
        lines.append(f'| {row[1]} | ' + depth_cells([row]) + ' |')
    for name, group in groups:
        lines.append(f'| **{name}** | ' + depth_cells(group) + ' |')
    if skipped:
        lines.append('')
        lines.append('Skipped: ' + '; '.join(f'{n} ({why})' for n, why in skipped) + '.')
    table = '\n'.join(lines) + '\n'
    with open(os.path.join(a.out, 'table.md'), 'w') as f:
        f.write(table)
    print(table)
    return 0


if __name__ == '__main__':
    sys.exit(main())
