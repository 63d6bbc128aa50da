#!/usr/bin/env python3
"""This code's dam break against SPlisHSPlasH's, in one sitting.

Runs the 2D dam break (a 1 m x 2 m column in a 4 m x 4 m tank) at spacing
DX with this code (`sph run dam-break`, its default scene) and with
SPlisHSPlasH 2.19 (WCSPH, `simulationMethod` 0, particle boundaries
`boundaryHandlingMethod` 0, particle radius DX/2), interleaved ROUNDS
times, on THREADS threads each, and prints each code's particle-steps per
second (all particles it steps, fluid and wall, over its mean time per
step) and the ratio of the medians.

    pip install pysplishsplash==2.19.0
    cargo build --release
    python3 xtask/peer/splishsplash_ratio.py [--dx 0.01] [--t-end 0.1] [--threads 1] [--rounds 2]
    python3 xtask/peer/splishsplash_ratio.py --dfsph [--dx 0.03] [--t-end 0.5] [--threads 1] [--rounds 3]
    python3 xtask/peer/splishsplash_ratio.py --set density_diffusion=none --set 'regularisation=[]'

`--set KEY=VALUE` (repeatable) edits this code's scene as `sph run --set`
does, for example to leave out the default's density diffusion and
particle shifting, which SPlisHSPlasH's WCSPH does not have, and compare
the same kind of step.

With `--dfsph` it compares time to solution instead: this code's
`eos=dfsph` (its default scene otherwise, ten output rows, VTK off: the
peer writes nothing, and each row re-evaluates the state) against SPlisHSPlasH's DFSPH (`simulationMethod` 4, its default
divergence tolerance 0.1 %, and the mean density error tolerance of
`--max-error`, 0.05 % by default as this code's `mean_tolerance`), each process's
wall time from start to end, with the steps each took and, for this
code, the max density error over its ten rows and the mean iterations
per solve; for the peer, its own mean density-error figure is not printed by
`splash`, so none is shown.

The peer needs the system's libGLdispatch.so.0 preloaded (found with
`ldconfig -p`); its scene is written to a temporary folder. This
machine's speed drifts by up to 2x over minutes, which is why the two
codes alternate.
"""

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import sysconfig
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def gl_dispatch():
    out = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True).stdout
    for line in out.splitlines():
        if "libGLdispatch.so.0" in line and "=>" in line:
            return line.split("=>")[1].strip()
    sys.exit("libGLdispatch.so.0 not found by ldconfig -p (SPlisHSPlasH needs it)")


def peer_scene(dx, t_end, method=0, max_error=None):
    model = os.path.join(sysconfig.get_path("scripts"), "data", "models", "UnitBox.obj")
    if not os.path.exists(model):
        sys.exit(f"{model} not found: is pysplishsplash 2.19.0 installed in this Python?")
    # DFSPH's tolerances sit in their own block of the configuration
    extra = {} if max_error is None else {"DFSPH": {"maxError": max_error, "maxErrorV": 0.1}}
    return {
        "Configuration": {
            **extra,
            "sim2D": True,
            "particleRadius": dx / 2,
            "simulationMethod": method,
            "boundaryHandlingMethod": 0,
            "gravitation": [0, -9.81, 0],
            "cflMethod": 1,
            "cflFactor": 1,
            "cflMaxTimeStepSize": 0.005,
            "stopAt": t_end,
            "enableVTKExport": False,
            "enablePartioExport": False,
            "enableRigidBodyExport": False,
            "enableStateExport": False,
            "pause": False,
        },
        "Materials": [
            {"id": "Fluid", "density0": 1000, "viscosityMethod": 1, "Standard viscosity": {"viscosity": 0.0}}
        ],
        "RigidBodies": [
            {
                "geometryFile": model,
                "translation": [2.0, 2.0, 0],
                "scale": [4, 4, 1],
                "isDynamic": False,
                "isWall": True,
                "mapInvert": True,
                "mapThickness": 0.0,
                "mapResolution": [30, 30, 20],
            }
        ],
        "FluidBlocks": [{"denseMode": 0, "start": [0.0, 0.0, -0.5], "end": [1.0, 2.0, 0.5]}],
    }


def splash(scene_path, out_dir, threads, preload):
    """Run `splash` on a scene: its wall time and its printed output."""
    import time
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), LD_PRELOAD=preload)
    exe = shutil.which("splash") or sys.exit("splash not found: pip install pysplishsplash==2.19.0")
    start = time.perf_counter()
    p = subprocess.run(
        [exe, "--no-gui", "--no-cache", scene_path, "--output-dir", out_dir],
        capture_output=True, text=True, env=env, timeout=1800,
    )
    text = p.stdout + p.stderr
    if p.returncode != 0:
        sys.exit(f"SPlisHSPlasH failed (exit {p.returncode}):\n{text[-2000:]}")
    return time.perf_counter() - start, text


def run_peer(scene_path, out_dir, threads, preload):
    _, text = splash(scene_path, out_dir, threads, preload)
    fluid = re.search(r"Number of fluid particles: (\d+)", text)
    wall = re.search(r"Number of boundary particles: (\d+)", text)
    step = re.search(r"Average time: SimStep: ([0-9.eE+-]+) ms", text)
    if not (fluid and wall and step):
        sys.exit(f"SPlisHSPlasH printed no particle counts or step time:\n{text[-2000:]}")
    n = int(fluid.group(1)) + int(wall.group(1))
    return n, n / (float(step.group(1)) * 1e-3)


def run_peer_timed(scene_path, out_dir, threads, preload):
    """Wall time of the whole `splash` process, its steps and iterations."""
    secs, text = splash(scene_path, out_dir, threads, preload)

    def num(pattern):
        m = re.search(pattern, text)
        return float(m.group(1)) if m else float("nan")

    avg, total = num(r"Average time: SimStep: ([0-9.eE+-]+) ms"), num(r"Time sum: SimStep: ([0-9.eE+-]+) ms")
    return secs, {
        "steps": round(total / avg) if avg > 0 else None,
        "iterations": num(r"Average number: DFSPH - iterations: ([0-9.eE+-]+)"),
        "iterations_v": num(r"Average number: DFSPH - iterationsV: ([0-9.eE+-]+)"),
    }


def run_ours_timed(dx, t_end, threads, out_dir, extra=()):
    """Wall time of the whole `sph run` process under DFSPH, and its summary."""
    import time
    sph = os.path.join(ROOT, "target", "release", "sph")
    if not os.path.exists(sph):
        sys.exit(f"{sph} not found: cargo build --release first")
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    # ten output rows (the peer writes none; each row re-evaluates the state)
    sets = [f"dx={dx}", f"t_end={t_end}", "output.vtk=false", "eos=dfsph", f"output_every={t_end / 10}",
            f"snapshot_every={t_end}", *extra]
    cmd = [sph, "run", "dam-break", "--quiet", "--overwrite", "--out", out_dir]
    for s in sets:
        cmd += ["--set", s]
    start = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1800)
    secs = time.perf_counter() - start
    if p.returncode != 0:
        sys.exit(f"sph run failed (exit {p.returncode}):\n{p.stdout[-2000:]}{p.stderr[-2000:]}")
    with open(os.path.join(out_dir, "summary.json")) as f:
        return secs, json.load(f)["metrics"]


def dfsph_main(a, preload, tmp):
    scene_path = os.path.join(tmp, "scene.json")
    with open(scene_path, "w") as f:
        json.dump(peer_scene(a.dx, a.t_end, method=4, max_error=a.max_error), f, indent=1)
    ours, peer = [], []
    for r in range(a.rounds):
        secs, m = run_ours_timed(a.dx, a.t_end, a.threads, os.path.join(tmp, "ours"), a.set)
        ours.append(secs)
        psecs, pm = run_peer_timed(scene_path, os.path.join(tmp, "peer"), a.threads, preload)
        peer.append(psecs)
        print(f"round {r + 1}: this code (dfsph) {secs:.2f} s, {int(m['steps'])} steps, "
              f"{m.get('pressure_iterations_mean', float('nan')):.1f} iterations per solve (both solves), "
              f"max density error {100 * m['max_density_error']:.2f} %; "
              f"SPlisHSPlasH DFSPH {psecs:.2f} s, {pm['steps']} steps, "
              f"{pm['iterations']:.1f} + {pm['iterations_v']:.1f} iterations per step (density + divergence)")
    ratio = statistics.median(ours) / statistics.median(peer)
    print(f"dx {a.dx}, t_end {a.t_end} s, {a.threads} thread(s): time to solution, this code over "
          f"SPlisHSPlasH (medians): {ratio:.2f}x (above 1: this code is slower)")


def run_ours(dx, t_end, threads, out_dir, extra=()):
    sph = os.path.join(ROOT, "target", "release", "sph")
    if not os.path.exists(sph):
        sys.exit(f"{sph} not found: cargo build --release first")
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    sets = [f"dx={dx}", f"t_end={t_end}", "output.vtk=false", f"snapshot_every={t_end}", *extra]
    cmd = [sph, "run", "dam-break", "--quiet", "--overwrite", "--out", out_dir]
    for s in sets:
        cmd += ["--set", s]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1800)
    if p.returncode != 0:
        sys.exit(f"sph run failed (exit {p.returncode}):\n{p.stdout[-2000:]}{p.stderr[-2000:]}")
    with open(os.path.join(out_dir, "summary.json")) as f:
        m = json.load(f)["metrics"]
    return int(m["particles"]), m["particle_steps_per_s"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dx", type=float, default=0.01)
    ap.add_argument("--t-end", type=float, default=0.1)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--dfsph", action="store_true", help="time to solution, DFSPH against DFSPH")
    ap.add_argument("--max-error", type=float, default=0.05,
                    help="the peer's DFSPH mean density error tolerance in percent (this code's dfsph default, 5e-4, is 0.05)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="an edit of this code's scene, as `sph run --set` (repeatable)")
    a = ap.parse_args()
    preload = gl_dispatch()
    tmp = tempfile.mkdtemp(prefix="sph-peer-")
    if a.dfsph:
        dfsph_main(a, preload, tmp)
        shutil.rmtree(tmp, ignore_errors=True)
        return
    scene_path = os.path.join(tmp, "scene.json")
    with open(scene_path, "w") as f:
        json.dump(peer_scene(a.dx, a.t_end), f, indent=1)
    ours, peer = [], []
    for r in range(a.rounds):
        n_ours, rate = run_ours(a.dx, a.t_end, a.threads, os.path.join(tmp, "ours"), a.set)
        ours.append(rate)
        n_peer, prate = run_peer(scene_path, os.path.join(tmp, "peer"), a.threads, preload)
        peer.append(prate)
        print(f"round {r + 1}: this code {rate:.3e} ({n_ours} particles), "
              f"SPlisHSPlasH WCSPH {prate:.3e} ({n_peer} particles) particle-steps/s")
    ratio = statistics.median(ours) / statistics.median(peer)
    edits = "".join(f" --set {e}" for e in a.set)
    print(f"dx {a.dx}, t_end {a.t_end} s, {a.threads} thread(s){edits}: ratio of medians {ratio:.2f}x")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
