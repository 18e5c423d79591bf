"""How fast the viewer starts and answers an edit: start-up on a cold numba cache, the first
detection's pause, mesh rebuild time, and click-to-highlight in Chromium.

0. Start-up on a cold numba cache (a fresh NUMBA_CACHE_DIR, as in a fresh checkout): a child
   process starts the viewer as `seapot serve` does; the time from spawning it to (a) the
   address printed, (b) a headless Chromium page showing the house (ready to click), (c) the
   agent's first step done (it moves), and (d) the first-detection pause: the longest single
   agent step from dropping an obstacle in its way, right after (c), to the local policy being
   solved. Measured the viewer's way (kernels run as Python while a second process compiles
   them, `web.precompile`; it also says when that process was done) and the baseline's (each
   kernel compiles on its first call), each on its own cold cache.
   Targets: (b) under 5 s (issue 15), (c) 5 s or less (issue 24), (d) under 0.5 s (issue 15).

1. Mesh rebuild of the Minecraft-like house (exposed faces, numpy, plus the GLB encoding that
   is sent to the browser), against one trimesh box per solid voxel, measured in the same run.
   Target (issue 8): under 20 ms.
2. In headless Chromium (Debian's, software WebGL) on the household: the time from the click
   that drops an obstacle to (a) the obstacle being drawn on the page and (b) SEAPoT's closure
   highlight being drawn, each measured inside the page: from the click's pointerup to the
   first animation frame whose pixels show the new colour (read back from the canvas).
   Target (issue 8): (b) under 1 second. (b) needs a method that emits SubspaceExtracted
   (SEAPoT); without one it is reported as skipped.

Run: python benchmarks/viewer.py [--repeats R] [--method seapot] [--speed STEPS_PER_S] [--skip-cold]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import voxelhome  # noqa: E402
from web.glb import colored_mesh, unlit_glb  # noqa: E402
from web.mesh import build_mesh, to_glb  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", "--no-first-run", "--disable-quic"]


def time_ms(fn, repeats: int) -> float:
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        runs.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(runs)


def boxes_baseline(voxels: np.ndarray) -> bytes:
    """The naive mesh: one trimesh box per solid voxel, concatenated, as GLB."""
    import trimesh

    parts = []
    for x, y, z in np.argwhere(voxels != 0):
        b = trimesh.creation.box(extents=(1, 1, 1))
        b.apply_translation((x + 0.5, -y - 0.5, z + 0.5))
        parts.append(b)
    mesh = trimesh.util.concatenate(parts)
    colors = np.full((len(mesh.vertices), 3), 128, np.uint8)
    return unlit_glb(colored_mesh(mesh.vertices, mesh.faces, colors))


def bench_mesh(repeats: int) -> None:
    world = voxelhome.get_house("minecraft").build()
    v = world.voxels
    mesh = build_mesh(v)
    build = time_ms(lambda: build_mesh(v), repeats)
    full = time_ms(lambda: to_glb(build_mesh(v)), repeats)
    base = time_ms(lambda: boxes_baseline(v), max(1, repeats // 10))
    print(f"mesh rebuild, minecraft house {v.shape[0]}x{v.shape[1]}x{v.shape[2]} "
          f"({int((v != 0).sum())} solid voxels, {mesh.n_triangles} triangles):")
    print(f"  exposed faces (numpy)        {build:8.2f} ms")
    print(f"  + GLB encoding (what is sent) {full:7.2f} ms   target < 20 ms: {'met' if full < 20 else 'MISSED'}")
    print(f"  baseline, a box per voxel    {base:8.2f} ms   ratio {base / full:.0f}x")


# In-page timing: from the click's pointerup to the first frame whose pixel at `point` has
# the wanted colour (within tol). The canvas keeps its drawing buffer (viser sets
# preserveDrawingBuffer), so a 1-pixel read after each frame is cheap and exact.
ARM = """([points, rgb, tol, blueish]) => { window.__benchResult = new Promise((resolve) => {
  const m = window.__viserMutable, canvas = m.canvas;
  const gl = canvas.getContext('webgl2') || canvas.getContext('webgl');
  const r = canvas.getBoundingClientRect(), sx = canvas.width / r.width, sy = canvas.height / r.height;
  let t0 = null;
  canvas.addEventListener('pointerup', () => { t0 = performance.now(); }, {once: true, capture: true});
  const px = new Uint8Array(4);
  const wanted = ([x, y]) => {
    gl.readPixels(Math.round((x - r.left) * sx), Math.round(canvas.height - (y - r.top) * sy), 1, 1,
                  gl.RGBA, gl.UNSIGNED_BYTE, px);
    if (blueish) return px[2] > px[0] + 40 && px[2] > px[1] + 15;
    return Math.abs(px[0] - rgb[0]) <= tol && Math.abs(px[1] - rgb[1]) <= tol && Math.abs(px[2] - rgb[2]) <= tol;
  };
  const before = points.map(wanted);  // a point counts only when it turns to the colour
  const frame = () => {
    if (t0 !== null && points.some((p, i) => !before[i] && wanted(p))) { resolve(performance.now() - t0); return; }
    if (t0 !== null && performance.now() - t0 > 20000) { resolve(-1); return; }
    requestAnimationFrame(frame);
  };
  requestAnimationFrame(frame);
}); }"""
RESULT = "() => window.__benchResult"


def bench_browser(repeats: int, method: str | None, speed: float) -> None:
    if not os.path.exists(CHROMIUM):
        print(f"browser timings skipped: {CHROMIUM} is missing (apt-get install chromium)")
        return
    from playwright.sync_api import sync_playwright

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from test_viewer_browser import PROJECT, face_sideways, open_page  # the tests' page helpers

    from voxelhome.blocks import COLORS, OBSTACLE
    from web.app import ViewerApp
    from web.methods import method_names
    from web.scenarios import resolve_scenario

    seapot = method or next((m for m in method_names() if m.startswith("seapot")), None)
    drops, highlights = [], []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        for _ in range(repeats):
            for which in ("source", seapot):
                if which is None:
                    continue
                app = ViewerApp(resolve_scenario("household", method=which), shadows=False, playing=False,
                                speed=speed)
                app.start(port=0)
                try:
                    cell = face_sideways(app)
                    page = open_page(browser, f"http://127.0.0.1:{app.port}")
                    x, y = cell
                    target = page.evaluate(PROJECT, [x + 0.5, -y - 0.5, 1.0])
                    top = page.evaluate(PROJECT, [x + 0.5, -y - 0.5, 2.0])
                    if which == "source":
                        page.evaluate(ARM, [[top], [int(c) for c in COLORS[OBSTACLE]], 24, False])
                        page.mouse.click(*target)
                        drops.append(page.evaluate(RESULT))
                    else:
                        ax, ay, _ = app.agent_pose()
                        world = app.env.unwrapped.world
                        around = [(ax + dx, ay + dy) for dx in range(-2, 3) for dy in range(-2, 3)
                                  if (dx, dy) != (0, 0) and not world.is_blocked(ax + dx, ay + dy)]
                        points = [page.evaluate(PROJECT, [cx + fx, -cy - fy, 1.0]) for cx, cy in around
                                  for fx, fy in ((0.25, 0.25), (0.75, 0.75))]
                        page.evaluate(ARM, [points, [0, 0, 0], 0, True])
                        page.mouse.click(*target)
                        while not world.is_blocked(x, y):  # the agent walks on once the block is there
                            time.sleep(0.001)
                        app.play()
                        highlights.append(page.evaluate(RESULT))
                    page.close()
                finally:
                    app.close()
        browser.close()
    print("headless Chromium, household, software WebGL (in-page, pointerup to first frame showing it):")
    print(f"  click -> obstacle drawn       {statistics.median(drops):8.1f} ms  (median of {len(drops)})")
    if seapot is None:
        print("  click -> closure highlight    skipped: no SEAPoT method registered (seapot.registry)")
    else:
        ok = [h for h in highlights if h >= 0]
        if len(ok) < len(highlights):
            print(f"  ({len(highlights) - len(ok)} of {len(highlights)} runs showed no highlight within 20 s)")
        if not ok:
            print(f"  click -> closure highlight    never appeared within 20 s ({method or seapot}, {speed:g} steps/s)")
        else:
            med = statistics.median(ok)
            print(f"  click -> closure highlight    {med:8.1f} ms  (median of {len(ok)}, {seapot} at {speed:g} steps/s; "
                  f"target < 1000 ms: {'met' if med < 1000 else 'MISSED'})")


def child_cold_start(warm: bool) -> None:
    """The child of `bench_cold_start`: start as `seapot serve` does, report on stdout."""
    t0 = time.perf_counter()
    if warm:  # `seapot serve`'s first act (seapot.commands.serve.run)
        from web import precompile

        precompile.shared().start()
    from web.app import ViewerApp
    from web.scenarios import resolve_scenario

    def say(**kw):
        print(json.dumps(kw), flush=True)

    app = ViewerApp(resolve_scenario("household"), shadows=False, playing=False, warm=warm)
    url = app.start(port=0, wait=False)
    say(url=url, address_s=time.perf_counter() - t0)
    app.wait_ready()
    app.step(1)  # the agent moves
    say(agent_ready_s=time.perf_counter() - t0)
    sys.stdin.readline()  # the parent has its page; now the detection
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from test_viewer_browser import face_sideways

    cell = face_sideways(app)
    click_s = time.perf_counter() - t0
    app.place_obstacle(*cell)
    worst = 0.0
    for _ in range(200):
        t = time.perf_counter()
        app.step(1)
        worst = max(worst, time.perf_counter() - t)
        if any(e.kind == "local_policy_solved" for e in app.events):
            break
    compiled_s = None
    if warm:
        from web import precompile

        precompile.shared().done.wait(180)
        compiled_s = time.perf_counter() - t0
    say(pause_s=worst, click_s=click_s, compiled_s=compiled_s, events=[e.kind for e in app.events][:4])
    app.close()


def bench_cold_start() -> None:
    if not os.path.exists(CHROMIUM):
        print(f"cold start-up skipped: {CHROMIUM} is missing")
        return
    from playwright.sync_api import sync_playwright

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from test_viewer_browser import READY

    rows = {}
    load_before = os.getloadavg()[0]
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        for warm in (True, False):
            with tempfile.TemporaryDirectory(prefix="numba-cold-") as cache:
                env = {**os.environ, "NUMBA_CACHE_DIR": cache,
                       "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
                t0 = time.perf_counter()
                child = subprocess.Popen([sys.executable, __file__, "--child-cold-start", str(int(warm))], env=env,
                                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
                first = json.loads(child.stdout.readline())
                address_s = time.perf_counter() - t0
                page = browser.new_page(viewport={"width": 900, "height": 600})
                page.goto(first["url"])
                page.wait_for_function(READY, timeout=60_000)
                page_s = time.perf_counter() - t0
                moved = json.loads(child.stdout.readline())  # on the child's clock, which began later
                agent_s = moved["agent_ready_s"] + (address_s - first["address_s"])
                child.stdin.write("go\n")
                child.stdin.flush()
                last = json.loads(child.stdout.readline())
                child.wait(timeout=60)
                page.close()
                rows[warm] = (address_s, page_s, agent_s, last["pause_s"], last["click_s"], last["compiled_s"])
        browser.close()
    load_after = os.getloadavg()[0]
    print("start-up on a cold numba cache (household; seconds from spawning the viewer's process; "
          f"load average {load_before:.2f} before, {load_after:.2f} after, on {os.cpu_count()} cores):")
    print(f"  {'':34s}{'address':>9s}{'page ready':>12s}{'agent moves':>13s}{'first-detection pause':>23s}")
    for warm, label in ((True, "Python until compiled (the viewer)"), (False, "baseline: compile on first call")):
        a, p, r, d, c, _ = rows[warm]
        print(f"  {label:34s}{a:9.2f}{p:12.2f}{r:13.2f}{d:17.2f} (at {c:.1f} s)")
    a, p, r, d, c, k = rows[True]
    print(f"  the second process had compiled every kernel {k:.1f} s after launch; "
          "a detection after that pauses as on a warm cache")
    print(f"  targets: page ready < 5 s: {'met' if p < 5 else 'MISSED'}; agent moves <= 5 s (issue 24): "
          f"{'met' if r <= 5 else 'MISSED'}; first-detection pause < 0.5 s (issue 15): "
          f"{'met' if d < 0.5 else 'MISSED'} (baseline pause {rows[False][3]:.2f} s)")


def main() -> None:
    if len(sys.argv) == 3 and sys.argv[1] == "--child-cold-start":
        child_cold_start(bool(int(sys.argv[2])))
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="browser runs (mesh timings use 20x this)")
    parser.add_argument("--method", default=None, help="the SEAPoT method's name (default: the first seapot*)")
    parser.add_argument("--speed", type=float, default=30.0, help="agent steps per second after the click")
    parser.add_argument("--skip-cold", action="store_true", help="skip the cold-cache start-up timings")
    parser.add_argument("--cold-only", action="store_true", help="only the cold-cache start-up timings")
    args = parser.parse_args()
    if not args.skip_cold:
        bench_cold_start()
    if args.cold_only:
        return
    bench_mesh(20 * args.repeats)
    bench_browser(args.repeats, args.method, args.speed)


if __name__ == "__main__":
    main()
