"""The MLflow UI as a romexp user sees it, checked in headless Chromium (``make ui-check``).

Makes a small tracking store with the project's ``romexp`` (a categorical sweep
``planner=sqp,rti seed=0,1``, a numeric one ``planner.horizon_h=0.5,1 seed=0,1`` and a single
run, all tiny), unless ``--store`` already holds one; starts ``mlflow server`` on it; opens the
links romexp prints at 1600x1000 and 1440x900 (Playwright driving Chromium) and checks:

- runs view: the swept values then the key metrics, in that order, right after the run name and
  Created, every one of them inside the table at both widths (the MLflow Assistant panel closed;
  with it open, as on a first visit, at 1600 px what fits is reported); a sweep's parent row
  (``sweep:...``) is in the table, after the jobs;
- sweeps view: only the sweeps' parents;
- a job's page (the link romexp prints, ``workflowType=machine_learning``) opens in Model training
  mode, and its Model metrics tab shows the section ``series`` (the closed loop's per-step series)
  first, before the single-value "Model metrics";
- without ``workflowType`` the same page opens in GenAI mode (MLflow's default, reported only).

Screenshots and ``findings.json`` go to ``--out``. Exit status 1 when a check fails. Needs only
Playwright (``pip install playwright``) and a Chromium (``--chromium``, default the first of
chromium, chromium-headless-shell, google-chrome on PATH, else Playwright's own); romexp and
MLflow are the executables in ``--bin`` (the project's .venv/bin). Not part of ``make test``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

TINY = [  # tests/helpers/cli.py's tiny default experiment (seconds per run)
    "data.nx=8",
    "data.ny=8",
    "data.nz=8",
    "data.spinup_h=12",
    "data.train_days=0.5",
    "data.test_hours=4",
    "data.gap_h=1",
    "data.progress=false",
    "scenario.duration_h=1",
    "flow_model.n_modes=4",
    "skill.enabled=false",
]
SWEEPS = [
    ["-m", "planner.horizon_h=0.5", "planner=sqp,rti", "seed=0,1"],
    ["-m", "planner.horizon_h=0.5,1", "seed=0,1"],
    ["planner.horizon_h=0.5", "figures=false"],
]
KEY_METRICS = ["d_f_km", "twr50", "gamma_bar", "u_rms_mps", "j_cl", "runtime_s"]
SWEPT = ["romexp.planner", "planner.horizon_h", "seed"]  # the two sweeps' columns, seed last
SIZES = [(1600, 1000), (1440, 900)]
CLOSED_ASSISTANT = """
localStorage.setItem('mlflow.assistant.fab.autoOpenedOnFirstLoad_v1', 'true');
localStorage.setItem('mlflow.assistant.panelOpen_v1', 'false');
"""


class CheckError(Exception):
    """The check could not run (no store, no server, no browser)."""


def make_store(root: Path, bin_dir: Path) -> None:
    root.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, MPLBACKEND="Agg")
    for k in ("MLFLOW_TRACKING_URI", "ROMEXP_PARENT_RUN_ID", "ROMEXP_SWEEP_KEYS"):
        env.pop(k, None)
    for i, args in enumerate(SWEEPS):
        cmd = [str(bin_dir / "romexp"), *TINY, *args, f"tracking.root={root}"]
        cmd += [f"hydra.sweep.dir={root}/multi{i}", f"hydra.run.dir={root}/run{i}"]
        print("ui-check:", " ".join(cmd[1:]), flush=True)
        r = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True)
        (root / f"romexp{i}.log").write_text(r.stdout + r.stderr)
        if r.returncode:
            raise CheckError(f"romexp failed (exit {r.returncode}); see {root / f'romexp{i}.log'}")


def api(base: str, path: str, body: dict | None = None) -> dict:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=30) as resp:
        return json.loads(resp.read())


def start_server(db: Path, bin_dir: Path, port: int, log: Path) -> subprocess.Popen:
    cmd = [str(bin_dir / "mlflow"), "server", "--backend-store-uri", f"sqlite:///{db}"]
    cmd += ["--host", "127.0.0.1", "--port", str(port), "--workers", "1"]
    proc = subprocess.Popen(cmd, stdout=log.open("w"), stderr=subprocess.STDOUT)
    deadline = time.time() + 300
    while time.time() < deadline:
        if proc.poll() is not None:
            raise CheckError(f"mlflow server exited ({proc.returncode}); see {log}")
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/health", timeout=5)
            return proc
        except OSError:
            time.sleep(2)
    proc.terminate()
    raise CheckError(f"mlflow server on port {port} did not answer within 300 s; see {log}")


def headers(page) -> list[dict]:
    """The runs table's column headers left to right: col-id, text, left and right edge (px)."""
    return page.evaluate(
        """() => [...document.querySelectorAll('.ag-header-row-column .ag-header-cell')]
        .map(e => { const r = e.getBoundingClientRect();
          return {id: e.getAttribute('col-id'), text: e.innerText.trim(), left: r.left, right: r.right}; })
        .filter(h => h.id && h.id !== '0' && h.right > h.left).sort((a, b) => a.left - b.left)"""
    )


def table_box(page) -> tuple[float, float]:
    return tuple(
        page.evaluate(
            "() => { const r = document.querySelector('.ag-root').getBoundingClientRect(); return [r.left, r.right]; }"
        )
    )


def run_names(page) -> list[str]:
    """The runs' names in row order (the pinned left part of the table)."""
    return page.evaluate(
        """() => [...document.querySelectorAll('.ag-pinned-left-cols-container .ag-row')]
        .sort((a, b) => a.getBoundingClientRect().top - b.getBoundingClientRect().top)
        .map(r => (r.querySelector("[col-id='attributes.`Run Name`']") || r).innerText.trim().split('\\n').pop())"""
    )


def mode(page) -> str:
    """'GenAI' or 'Model training': which side of the UI's switch is selected (its sidebar)."""
    text = (
        page.locator("nav, aside").first.inner_text() if page.locator("nav, aside").count() else page.inner_text("body")
    )
    return "GenAI" if "Observability" in text or "Evaluation runs" in text else "Model training"


def check(base: str, out: Path, chromium: str | None) -> dict:
    from playwright.sync_api import sync_playwright  # type: ignore[import-not-found]  # not in .venv

    exp = api(base, "/api/2.0/mlflow/experiments/get-by-name?experiment_name=romexp")["experiment"]
    eid = exp["experiment_id"]
    runs = api(base, "/api/2.0/mlflow/runs/search", {"experiment_ids": [eid], "max_results": 200})["runs"]
    tags = {r["info"]["run_id"]: {t["key"]: t["value"] for t in r["data"].get("tags", [])} for r in runs}
    jobs = [r for r in runs if tags[r["info"]["run_id"]].get("romexp.kind") == "job"]
    parents = [r for r in runs if tags[r["info"]["run_id"]].get("romexp.kind") == "sweep"]
    if not jobs or not parents:
        raise CheckError(f"the store has {len(jobs)} sweep jobs and {len(parents)} sweeps; remove it to remake it")
    job = jobs[0]["info"]["run_id"]
    runs_view = f"/#/experiments/{eid}/runs?workflowType=machine_learning&viewStateShareKey=romexp-runs"
    sweeps_view = f"/#/experiments/{eid}/runs?workflowType=machine_learning&viewStateShareKey=romexp-sweeps"
    run_page = f"/#/experiments/{eid}/runs/{job}"
    found: dict = {"experiment_id": eid, "checks": [], "notes": []}

    def record(name: str, ok: bool, detail) -> None:
        found["checks"].append({"check": name, "ok": bool(ok), "detail": detail})
        print(f"ui-check: {'PASS' if ok else 'FAIL'} {name}: {detail}", flush=True)

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
        try:
            for w, h in SIZES:
                for assistant in ("closed", "open") if w == 1600 else ("closed",):
                    ctx = browser.new_context(viewport={"width": w, "height": h})
                    if assistant == "closed":
                        ctx.add_init_script(CLOSED_ASSISTANT)
                    page = ctx.new_page()
                    page.goto(base + runs_view)
                    page.wait_for_selector(".ag-center-cols-container .ag-row", timeout=180_000)
                    page.wait_for_timeout(2500)
                    shot = out / f"runs_{w}x{h}_assistant_{assistant}.png"
                    page.screenshot(path=str(shot))
                    hs = headers(page)
                    left, right = table_box(page)
                    ids = [x["id"] for x in hs]
                    want = [f"tags.`{k}`" if k.startswith("romexp.") else f"params.`{k}`" for k in SWEPT]
                    want += [f"metrics.`{m}`" for m in KEY_METRICS]
                    shown = [i for i in ids if i in want]
                    inside = [x["text"] for x in hs if x["id"] in want and x["right"] <= right + 1]
                    label = f"runs view {w}x{h}, assistant {assistant}"
                    found["notes"].append({"view": label, "headers": [x["text"] for x in hs], "table": [left, right]})
                    if assistant == "closed":
                        record(
                            f"{label}: columns in order",
                            shown == want and ids[:2] == ["attributes.`Run Name`", "runDateAndNestInfo"],
                            ids,
                        )
                        record(
                            f"{label}: all inside the table",
                            len(inside) == len(want),
                            f"{inside} within x <= {right:.0f}",
                        )
                        names = run_names(page)
                        first_parent = next((i for i, n in enumerate(names) if n.startswith("sweep:")), None)
                        n_jobs = sum(1 for n in names if not n.startswith("sweep:"))
                        record(
                            f"{label}: sweep parents listed after the jobs",
                            first_parent is not None and first_parent >= n_jobs,
                            names,
                        )
                    else:
                        found["notes"][-1]["inside"] = inside
                        print(f"ui-check: note {label}: {inside} inside the table (x <= {right:.0f})", flush=True)
                    ctx.close()
            ctx = browser.new_context(viewport={"width": 1600, "height": 1000})
            ctx.add_init_script(CLOSED_ASSISTANT)
            page = ctx.new_page()
            page.goto(base + sweeps_view)
            page.wait_for_selector(".ag-center-cols-container .ag-row", timeout=180_000)
            page.wait_for_timeout(2500)
            page.screenshot(path=str(out / "sweeps_1600x1000.png"))
            names = run_names(page)
            record(
                "sweeps view: the sweeps' parents only",
                bool(names) and all(n.startswith("sweep:") for n in names),
                names,
            )
            page.goto(base + run_page + "/model-metrics?workflowType=machine_learning")
            page.wait_for_selector("text=Model metrics", timeout=180_000)
            page.wait_for_function("document.querySelectorAll('.js-plotly-plot').length >= 5", timeout=180_000)
            page.wait_for_timeout(3000)
            page.screenshot(path=str(out / "run_model_metrics_1600x1000.png"))
            record("run link opens in Model training mode", mode(page) == "Model training", mode(page))
            sections = page.evaluate(  # the chart sections' headers, 'series (5)', top to bottom
                """() => { const re = /^[\\w .\\/-]+\\s*\\(\\d+\\)$/, hit = e => re.test((e.innerText || '').trim());
                return [...document.querySelectorAll('body *')].filter(e => hit(e) && ![...e.children].some(hit))
                .sort((a, b) => a.getBoundingClientRect().top - b.getBoundingClientRect().top)
                .map(e => e.innerText.trim().replace(/\\s+/g, ' ')); }"""
            )
            order = list(dict.fromkeys(s.split(" (")[0] for s in sections))
            record(
                "run charts: the series section before Model metrics",
                order[:2] == ["series", "Model metrics"],
                sections,
            )
            ctx.close()
            ctx = browser.new_context(viewport={"width": 1600, "height": 1000})
            ctx.add_init_script(CLOSED_ASSISTANT)
            page = ctx.new_page()
            page.goto(base + run_page)
            page.wait_for_selector("text=About this run", timeout=180_000)
            page.wait_for_timeout(2000)
            page.screenshot(path=str(out / "run_without_workflowType_1600x1000.png"))
            found["notes"].append({"view": "run page without workflowType", "mode": mode(page)})
            print(f"ui-check: note a run page opened without workflowType: {mode(page)} mode", flush=True)
        finally:
            browser.close()
    return found


def default_chromium() -> str | None:
    for name in ("chromium", "chromium-headless-shell", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return None  # Playwright's own (playwright install chromium)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", type=Path, default=Path(".venv/bin"), help="where romexp and mlflow are (.venv/bin)")
    ap.add_argument("--store", type=Path, default=Path("outputs/ui-check/store"), help="tracking root (made if empty)")
    ap.add_argument("--out", type=Path, default=Path("outputs/ui-check"), help="screenshots and findings.json")
    ap.add_argument("--port", type=int, default=5719)
    ap.add_argument("--chromium", default=default_chromium(), help="a Chromium executable (default: on PATH)")
    a = ap.parse_args(argv)
    try:
        import playwright  # type: ignore[import-not-found]  # noqa: F401
    except ImportError:
        print("ui-check: needs Playwright (pip install playwright) in the Python that runs it", file=sys.stderr)
        return 2
    a.out.mkdir(parents=True, exist_ok=True)
    store = a.store.resolve()
    server = None
    try:
        if not (store / "mlflow.db").is_file():
            make_store(store, a.bin.resolve())
        server = start_server(store / "mlflow.db", a.bin.resolve(), a.port, a.out / "server.log")
        found = check(f"http://127.0.0.1:{a.port}", a.out, a.chromium)
    except CheckError as exc:
        print(f"ui-check: {exc}", file=sys.stderr)
        return 2
    finally:
        if server is not None:
            server.terminate()
            server.wait(timeout=30)
    (a.out / "findings.json").write_text(json.dumps(found, indent=2) + "\n")
    failed = [c["check"] for c in found["checks"] if not c["ok"]]
    n = len(found["checks"])
    print(f"ui-check: {n - len(failed)} of {n} checks passed; screenshots in {a.out}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
