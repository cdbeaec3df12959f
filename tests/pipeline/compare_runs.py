#!/usr/bin/env python3
"""Compares two pipeline output roots (A, B: OUT/<take>/<stage>/ with manifests) file by file:
per take and stage, the files whose SHA-256 (from the manifests) match; of those that differ,
report.json is compared without its timings, PLY meshes by their largest vertex coordinate
difference (m). Usage: compare_runs.py A B"""
import json, sys, os, glob, struct, csv
A, B = sys.argv[1], sys.argv[2]
def outputs(root, take, stage):
    m = json.load(open(f"{root}/{take}/manifests/{stage}.json"))
    return {o['path']: o['sha256'] for o in m['outputs']}
def strip(o):
    if isinstance(o, dict): return {k: strip(v) for k, v in o.items() if not any(t in k for t in ('timing', 'seconds', '_s', 'fps', 'per_frame_ms', 'started'))}
    if isinstance(o, list): return [strip(v) for v in o]
    return o
def ply_vertices(path):
    data = open(path, 'rb').read()
    head_end = data.index(b'end_header\n') + len(b'end_header\n')
    head = data[:head_end].decode()
    n = int([l for l in head.splitlines() if l.startswith('element vertex')][0].split()[2])
    props = []
    inv = False
    for l in head.splitlines():
        if l.startswith('element'): inv = l.startswith('element vertex')
        elif l.startswith('property') and inv: props.append(l.split()[1])
    fmt = '<' + ''.join({'float': 'f', 'double': 'd', 'uchar': 'B'}[p] for p in props)
    size = struct.calcsize(fmt)
    return [struct.unpack_from(fmt, data, head_end + i * size)[:3] for i in range(n)]
tot_same = tot = 0
for take in sorted(os.listdir(A)):
    for mf in sorted(glob.glob(f"{A}/{take}/manifests/*.json")):
        stage = os.path.basename(mf)[:-5]
        if 'chunk' in stage: continue
        a, b = outputs(A, take, stage), outputs(B, take, stage)
        diff = sorted(p for p in a if a[p] != b.get(p)) + sorted(p for p in b if p not in a)
        tot += len(a); tot_same += len(a) - len(diff)
        notes = []
        worst = 0.0
        for p in diff:
            pa, pb = f"{A}/{take}/{stage}/{p}", f"{B}/{take}/{stage}/{p}"
            if p.endswith('report.json'):
                same = strip(json.load(open(pa))) == strip(json.load(open(pb)))
                notes.append(f"{p}: {'only timings differ' if same else 'CONTENT DIFFERS'}")
            elif p.endswith('.ply'):
                va, vb = ply_vertices(pa), ply_vertices(pb)
                worst = max(worst, max(abs(x - y) for u, v in zip(va, vb) for x, y in zip(u, v)))
            else:
                notes.append(f"{p}: differs")
        plys = [p for p in diff if p.endswith('.ply')]
        if plys: notes.append(f"{len(plys)} PLY differ, worst coordinate {worst:.3g} m")
        print(f"{take} {stage}: {len(a) - len(diff)}/{len(a)} files identical; " + "; ".join(notes))
print(f"total {tot_same}/{tot} identical")
