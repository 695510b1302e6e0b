"""``romexp-ble``: fly romexp's navigator and BLE's own agents inside BLE 1.0.1's simulator.

    romexp-ble --seeds 1000-1049 --workers 2 --out outputs/ble/ble.json            # preset experiment=ble
    romexp-ble --seeds 1000-1049 --out raw.json --agents romexp --label raw navigator.correction=null
    romexp-ble --table outputs/ble/ble.json raw.json                                # the paired table only

Positional arguments are Hydra overrides of the navigator, on the ``ble`` preset unless they name
another ``experiment=``;
the composed config must have a ``navigator`` node (``romexp/conf/experiment/ble.yaml``).
``--agents``: any of ``romexp`` (the navigator, shown as ``--label``), ``station_seeker``,
``perciatelli44`` and ``random`` (BLE's agents). Every episode runs in a BLE worker process
(``romexp/ble/worker.py``, BLE's own virtualenv made by ``make ble-setup``) built and seeded as
BLE's ``eval.py``; the navigator runs in this environment and hears from the worker only what a
balloon knows (``romexp.ble.worker``). ``--out`` is written after every finished chunk of seeds
and reused: a run with the same agent, label and navigator config skips the seeds it already
has (``--fresh`` reruns them), so an interrupted run loses at most the chunks in flight.
The table: TWR50 mean +- SEM (std / sqrt(n)) per agent, control time per act and per episode,
and the paired differences (the same seeds) of the first agent against the others.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import datetime as dt
import json
import multiprocessing as mp
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

import romexp
from romexp.ble import stats

WORKER = Path(__file__).resolve().with_name("worker.py")
BLE_AGENTS = ("station_seeker", "perciatelli44", "random")  # BLE's own, run inside its worker
FLOORS = ("stay", "greedy")  # romexp's floors (romexp.agent.simple), in either simulator
# the truth ceiling's planning data with --truth continuous: the true wind every 250 Pa (BLE's error
# varies on 590-970 Pa in most harmonics), on the forecast's 50-km, hourly nodes
TRUTH_PRESSURES_PA = np.arange(5000.0, 14000.0 + 1.0, 250.0)
OWN_AGENTS = ("truth",)  # the navigator planning in the true wind (the ceiling; in BLE from --starts' draws)
DEFAULT_OVERRIDES = ["experiment=ble"]
CHUNK = 5  # seeds per worker process (BLE's import costs ~10 s)


class BLERunError(Exception):
    """A romexp-ble argument or set-up problem: one line naming it and the fix."""


def parse_seeds(text: str) -> list[int]:
    """'1000-1049' or '1000,1003,1010-1012' -> the seeds (ascending as given, no repeats)."""
    out: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        try:
            if "-" in part:
                a, b = (int(v) for v in part.split("-"))
                if b < a:
                    raise ValueError
                out.extend(range(a, b + 1))
            else:
                out.append(int(part))
        except ValueError:
            raise BLERunError(
                f"--seeds={text!r}: {part!r} is not a seed or a range A-B with A <= B (e.g. --seeds 1000-1049)"
            ) from None
    if any(s < 0 for s in out) or len(set(out)) != len(out):
        raise BLERunError(f"--seeds={text!r}: seeds must be non-negative and not repeated")
    return out


def find_ble_python(given: str | None) -> str:
    """BLE's interpreter: --ble-python, $ROMEXP_BLE_PYTHON, ./.ble-venv, or the checkout's .ble-venv."""
    cands = [given] if given else []
    if os.environ.get("ROMEXP_BLE_PYTHON"):
        cands.append(os.environ["ROMEXP_BLE_PYTHON"])
    cands += [
        str(Path.cwd() / ".ble-venv/bin/python"),
        str(Path(romexp.__file__).resolve().parents[1] / ".ble-venv/bin/python"),
    ]
    for c in cands:
        if c and Path(c).is_file():
            r = subprocess.run([c, "-c", "import balloon_learning_environment"], capture_output=True, text=True)
            if r.returncode == 0:
                return c
            if given or c == os.environ.get("ROMEXP_BLE_PYTHON"):
                raise BLERunError(f"BLE python {c}: cannot import balloon_learning_environment; run 'make ble-setup'")
    raise BLERunError(
        "BLE is not set up (no .ble-venv/bin/python with balloon-learning-environment 1.0.1): run 'make ble-setup' "
        "in the romexp checkout, or pass --ble-python PATH / set ROMEXP_BLE_PYTHON"
    )


def with_preset(overrides) -> list[str]:
    """The overrides on the ``ble`` preset unless they name an ``experiment=`` of their own."""
    overrides = list(overrides)
    if any(o.lstrip("+~").startswith("experiment=") for o in overrides):
        return overrides
    return [*DEFAULT_OVERRIDES, *overrides]


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def navigator_config(overrides: list[str]) -> dict:
    """The ``navigator`` node of romexp's config composed with ``overrides`` (a plain dict)."""
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf import OmegaConf

    from romexp.agent.config import CONF_DIR

    tries = [list(overrides)]
    alt = [
        ("+" + o if o.startswith("experiment=") else o[1:] if o.startswith("+experiment=") else o) for o in overrides
    ]
    if alt != list(overrides):
        tries.append(alt)
    err: Exception | None = None
    for ov in tries:
        try:
            with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
                cfg = compose("config", overrides=ov)
            break
        except HydraException as exc:
            err = exc
    else:
        raise BLERunError(f"navigator overrides {overrides}: {str(err).splitlines()[0]}")
    nav = cfg.get("navigator")
    if nav is None or "_target_" not in nav:
        raise BLERunError(
            f"navigator overrides {overrides}: the config has no navigator node; choose a navigator preset, "
            "e.g. experiment=ble"
        )
    return OmegaConf.to_container(nav, resolve=True)  # type: ignore[return-value]


def build_navigator(cfg: dict):
    from hydra.utils import instantiate

    return instantiate(cfg, _convert_="all")


def _task(job: dict) -> list[dict]:
    """One worker process: ``job['agent']`` on ``job['seeds']``; returns their results (BLAS on
    one thread: the workers are the parallelism)."""
    import scipy.linalg  # noqa: F401  (its own OpenBLAS, loaded before the limit so that it is limited too)

    from romexp.threads import single_thread_blas

    with single_thread_blas():
        return _run_task(job)


def _own_task(job: dict) -> list[dict]:
    """Episodes in romexp's own simulator (``romexp.sim.pressure_balloon``) on the strato files."""
    from romexp.agent.simple import GreedyLevelController, StayController
    from romexp.ble.controller import NavigatorController, TruthNavigatorController
    from romexp.sim import pressure_balloon as pb
    from romexp.sim.sun import PressureRates
    from romexp.sim.wind_error import SimplexWindError

    rates = PressureRates()
    q = rates.ceiling_quantiles
    out = []
    for seed in job["seeds"]:
        ep = job["episodes"][str(seed)]
        episode = pb.strato_episode(ep["folder"], ep["k"])
        rng = np.random.default_rng(seed)
        start = pb.ble_like_start(rng)
        ceiling = float(rng.uniform(q[0], q[-1])) if q is not None else 6000.0
        when = None
        limits = {"p_floor_pa": pb.P_FLOOR_PA, "p_low_pa": pb.P_LOW_PA}
        init = job["starts"].get(str(seed))
        if init is not None:  # the state, time and place BLE started this seed in (the sun's)
            start = (init["x_km"], init["y_km"], init["pressure_pa"])
            when = dt.datetime.fromisoformat(init["date_time"])
            episode = {**episode, "lat_deg": init.get("lat_deg", episode["lat_deg"])}
            episode["lon_deg"] = init.get("lon_deg", episode["lon_deg"])
            limits = {k: init.get(k, v) for k, v in limits.items()}
            ceiling = float(init.get("ble_ceiling_pa", ceiling))  # BLE's balloon's, when measured
        truth = None
        if job.get("truth", "grid") == "continuous":  # the forecast plus BLE's error at the exact point
            noise = (init or {}).get("noise")
            error = SimplexWindError.from_record(noise) if noise else SimplexWindError.random(rng)
            truth = pb.ForecastPlusError(episode["forecast"], error)
        agent = job["agent"]
        ctrl: StayController | GreedyLevelController | NavigatorController
        if agent == "stay":
            ctrl = StayController()
        elif agent == "greedy":
            ctrl = GreedyLevelController()
        else:
            nav = build_navigator(job["navigator"])
            if agent == "truth" and truth is not None:  # the ceiling: planning in the true wind
                ctrl = TruthNavigatorController(nav, {seed: truth.error}, TRUTH_PRESSURES_PA)
            else:
                if agent == "truth":  # ... which is the truth file's
                    nav.correction = None
                    episode = {**episode, "forecast": episode["truth"]}
                ctrl = NavigatorController(nav)
        r = pb.run_episode(
            ctrl,
            episode,
            start,
            ceiling,
            rates=rates,
            start_date_time=when,
            noise_mps=job["noise_mps"],
            seed=seed,
            max_steps=job["max_steps"],
            truth=truth,
            pump_spread=pb.PumpSpread() if job.get("pump_spread") else None,
            **limits,
        )
        r["initial"] = {"x_km": start[0], "y_km": start[1], "pressure_pa": start[2], "ceiling_pa": ceiling}
        out.append(r)
    return out


def converse(proc: subprocess.Popen, controller: Any) -> list[dict]:
    """Answer a ``worker.py`` process's messages (its stdin/stdout pipes, text mode) with ``controller``
    (``begin(env)``, ``act(state) -> 0/1/2``, optional ``stats()``) until it ends; returns its episodes'
    results. ``controller`` None: a BLE agent's worker, which only sends results."""
    assert proc.stdin is not None and proc.stdout is not None
    results = []
    for line in proc.stdout:
        msg = json.loads(line)
        op = msg["op"]
        if op == "result":
            results.append(msg["result"])
            continue
        assert controller is not None, f"unexpected message {op} from a BLE agent"
        if op == "begin":
            controller.begin(msg["env"])
            reply: dict = {"ok": True}
        elif op == "act":
            reply = {"action": controller.act(msg["state"])}
        else:  # end
            stats_fn = getattr(controller, "stats", None)
            reply = {"ok": True, "stats": stats_fn() if callable(stats_fn) else {}}
        proc.stdin.write(json.dumps(reply) + "\n")
        proc.stdin.flush()
    return results


def _run_task(job: dict) -> list[dict]:
    if job["sim"] == "romexp":
        return _own_task(job)
    cmd = [
        job["python"],
        str(WORKER),
        "--seeds",
        ",".join(map(str, job["seeds"])),
        "--max-steps",
        str(job["max_steps"]),
    ]
    pipe = job["kind"] in ("romexp", "truth", *FLOORS)
    cmd += ["--agent", "pipe" if pipe else job["agent"]]
    Path(job["log"]).parent.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, TF_CPP_MIN_LOG_LEVEL="3", PYTHONUNBUFFERED="1", OMP_NUM_THREADS="1")
    controller: Any = None
    if pipe:
        from romexp.agent.simple import GreedyLevelController, StayController
        from romexp.ble.controller import NavigatorController, TruthNavigatorController
        from romexp.sim.wind_error import SimplexWindError

        kind = job["kind"]
        if kind == "truth":
            errors = {int(s): SimplexWindError.from_record(job["starts"][str(s)]["noise"]) for s in job["seeds"]}
            controller = TruthNavigatorController(build_navigator(job["navigator"]), errors, TRUTH_PRESSURES_PA)
        elif kind == "romexp":
            controller = NavigatorController(build_navigator(job["navigator"]))
        else:
            controller = StayController() if kind == "stay" else GreedyLevelController()
    results: list[dict] = []
    with open(job["log"], "a") as log:
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log, text=True, env=env)
        try:
            results = converse(proc, controller)
        finally:
            if proc.poll() is None and proc.stdin is not None:
                proc.stdin.close()
            rc = proc.wait()
    if rc != 0 or len(results) != len(job["seeds"]):
        raise RuntimeError(
            f"BLE worker for {job['agent']} on seeds {job['seeds']} failed (exit {rc}); see {job['log']}"
        )
    return results


def strato_seeds(folder) -> dict:
    """{seed: {folder, k}} of a strato-layout folder (the truth files' ``episode_seed``)."""
    import xarray as xr

    if folder is None or not Path(folder).is_dir():
        raise BLERunError(f"--data={folder!r}: not a folder; give the strato set (e.g. ../shared/data/strato)")
    dates = sorted(p.name[len("truth_") : -3] for p in Path(folder).glob("truth_*.nc"))
    out = {}
    for k, d in enumerate(dates):
        with xr.open_dataset(Path(folder) / f"truth_{d}.nc") as ds:
            if "episode_seed" in ds.attrs:
                out[str(int(ds.attrs["episode_seed"]))] = {"folder": str(Path(folder).resolve()), "k": k}
    return out


def _save(path: Path, data: dict) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=str))
    os.replace(tmp, path)


def run(args) -> dict:
    seeds = parse_seeds(args.seeds)
    agents = [a.strip() for a in args.agents.split(",") if a.strip()]
    known = (*FLOORS, *OWN_AGENTS, *(BLE_AGENTS if args.sim == "ble" else ()))
    bad = [a for a in agents if a != "romexp" and a not in known]
    if bad or not agents:
        raise BLERunError(f"--agents={args.agents!r}: with --sim {args.sim} choose from romexp, {', '.join(known)}")
    if args.truth == "continuous" and args.sim != "romexp":
        raise BLERunError("--truth continuous: only with --sim romexp (BLE's simulator has its own truth)")
    if args.pump_spread and args.sim != "romexp":
        raise BLERunError("--pump-spread: only with --sim romexp (BLE's simulator has its own pump)")
    if args.workers < 1:
        raise BLERunError(f"--workers={args.workers}: must be >= 1")
    overrides = with_preset(args.overrides)
    nav_cfg = navigator_config(overrides) if ("romexp" in agents or "truth" in agents) else None
    if nav_cfg is not None:
        build_navigator(nav_cfg)  # a bad navigator config fails here, before any episode
    episodes: dict = {}
    starts: dict = {}
    if args.sim == "ble":
        python = find_ble_python(args.ble_python)
    else:
        python = ""
        episodes = strato_seeds(args.data)
        missing = [s for s in seeds if str(s) not in episodes]
        if missing:
            raise BLERunError(
                f"--data={args.data!r}: no strato episode for seeds {missing[:5]}{'...' if len(missing) > 5 else ''} "
                f"(it has {len(episodes)}: the files' episode_seed); BLE's own episodes of more seeds: "
                "romexp/ble/worker.py --agent none --seeds S,T --dump FOLDER (docs/ble.md)"
            )
    ceilings: dict[str, float] = {}  # BLE's balloon's measured ceiling per seed (benchmarks/ble_ceilings.py)
    for f in args.starts or []:
        for ag in json.loads(Path(f).read_text()).get("agents", {}).values():
            for sd, r in ag.get("results", {}).items():
                ini = r.get("initial", {})
                if "date_time" in ini and (sd not in starts or ("noise" in ini and "noise" not in starts[sd])):
                    starts[sd] = ini
                if "ble_ceiling_pa" in ini:
                    ceilings[sd] = float(ini["ble_ceiling_pa"])
    for sd, c in ceilings.items():
        if sd in starts:
            starts[sd] = {**starts[sd], "ble_ceiling_pa": c}
    if "truth" in agents and args.sim == "ble":
        lack = [s for s in seeds if "noise" not in starts.get(str(s), {})]
        if lack:
            raise BLERunError(
                f"--agents truth: the ceiling needs each seed's forecast-error draws, and --starts has none for seeds "
                f"{lack[:5]}{'...' if len(lack) > 5 else ''}; record them with `worker.py --agent initial` "
                "(benchmarks/results/ble_runs/starts.json has seeds 1000-1049)"
            )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    data = json.loads(out.read_text()) if out.is_file() and not args.fresh else {}
    data.setdefault("agents", {})
    data.update(
        romexp_version=romexp.__version__,
        command=" ".join(["romexp-ble", *sys.argv[1:]]),
        max_steps=args.max_steps,
    )
    jobs = []
    for agent in agents:
        label = args.label if agent == "romexp" else agent
        if agent == "truth" and args.label != "romexp":  # another navigator's ceiling: its own label
            label = f"{args.label}_truth"
        entry = {
            "kind": agent,
            "sim": args.sim,
            "navigator": nav_cfg if agent in ("romexp", "truth") else None,
            "noise_mps": args.noise_mps,
            **({"truth": "continuous"} if args.truth == "continuous" else {}),
            **({"ceilings": "ble"} if args.sim == "romexp" and ceilings else {}),
            **({"pump_spread": "ble"} if args.pump_spread else {}),
        }
        if agent == "romexp":
            entry["overrides"] = overrides
        old = data["agents"].get(label)
        same = old is not None and all(old.get(k) == v for k, v in entry.items())
        if not same or old.get("max_steps", 960) != args.max_steps:
            old = {**entry, "max_steps": args.max_steps, "results": {}}
        data["agents"][label] = old
        todo = [s for s in seeds if str(s) not in old["results"]]
        if len(todo) < len(seeds):
            print(f"romexp-ble: {label}: reusing {len(seeds) - len(todo)} finished seeds from {out}", flush=True)
        size = max(1, min(CHUNK, -(-len(todo) // args.workers)))  # every worker busy on a short list
        for i in range(0, len(todo), size):
            jobs.append(
                {
                    "agent": agent,
                    "label": label,
                    "kind": entry["kind"],
                    "seeds": todo[i : i + size],
                    "python": python,
                    "sim": args.sim,
                    "navigator": nav_cfg,
                    "episodes": {str(s): episodes[str(s)] for s in todo[i : i + size]} if episodes else {},
                    "starts": {str(s): starts[str(s)] for s in todo[i : i + size] if str(s) in starts},
                    "noise_mps": args.noise_mps,
                    "truth": args.truth,
                    "pump_spread": bool(args.pump_spread),
                    "max_steps": args.max_steps,
                    "log": str(out.with_suffix("")) + f".logs/{label}_{todo[i]}.log",
                }
            )
    _save(out, data)
    t0 = time.perf_counter()
    failed = []
    pool = cf.ProcessPoolExecutor(max_workers=args.workers, mp_context=mp.get_context("spawn"))
    term = signal.signal(signal.SIGTERM, _interrupt) if threading.current_thread() is threading.main_thread() else None
    try:
        futs = {pool.submit(_task, j): j for j in jobs}
        for fut in cf.as_completed(futs):
            j = futs[fut]
            try:
                res = fut.result()
            except Exception as exc:  # one failed chunk must not lose the others' results
                failed.append(f"{j['label']} {j['seeds']}: {exc}")
                print(f"romexp-ble: FAILED {failed[-1]}", flush=True)
                continue
            for r in res:
                data["agents"][j["label"]]["results"][str(r["seed"])] = r
                print(
                    f"{j['label']:>16s} seed {r['seed']}: TWR50 {r['twr50']:.4f}  wall {r['wall_s']:.0f} s  "
                    f"control {r['controller_s']:.1f} s",
                    flush=True,
                )
            _save(out, data)
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: stop the workers (and their BLE processes), keep what finished
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            p.terminate()
        for p in procs:
            p.join(10)
        _save(out, data)
        n = sum(len(v.get("results", {})) for v in data["agents"].values())
        raise BLERunError(f"interrupted: {out} keeps the {n} finished episodes; the same command goes on") from None
    finally:
        if term is not None:
            signal.signal(signal.SIGTERM, term)
    pool.shutdown()
    data["wall_s_last_run"] = time.perf_counter() - t0
    _save(out, data)
    if failed:
        raise BLERunError(f"{len(failed)} chunk(s) failed: {'; '.join(failed)}")
    return data


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(
        prog="romexp-ble",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=__doc__.split("\n\n", 1)[1],
    )
    ap.add_argument("overrides", nargs="*", help="Hydra overrides selecting the navigator (default: experiment=ble)")
    ap.add_argument("--seeds", help="seeds A-B or a list (develop on 1000 and above; 0-999 are held out)")
    ap.add_argument("--workers", type=int, default=1, help="parallel episodes (one BLE process each)")
    ap.add_argument("--out", help="results JSON (per-seed TWR50 and timing); reused when it exists")
    ap.add_argument("--agents", default="romexp,station_seeker,perciatelli44")
    ap.add_argument(
        "--label", default="romexp", help="the name of the navigator's rows in --out (its ceiling's: LABEL_truth)"
    )
    ap.add_argument("--max-steps", type=int, default=960)
    ap.add_argument("--ble-python", default=None, help="BLE's interpreter (default .ble-venv/bin/python)")
    ap.add_argument("--fresh", action="store_true", help="rerun seeds already in --out")
    ap.add_argument("--sim", choices=["ble", "romexp"], default="ble", help="BLE's simulator or romexp's own")
    ap.add_argument("--data", default=None, help="--sim romexp: the strato folder (episodes by episode_seed)")
    ap.add_argument(
        "--starts",
        nargs="*",
        help="--sim romexp: BLE result files whose initial states to start from (and benchmarks/ble_ceilings.py's "
        "file: BLE's balloon ceilings)",
    )
    ap.add_argument("--noise-mps", type=float, default=0.0, help="--sim romexp: noise std of the measured drift")
    ap.add_argument(
        "--truth",
        choices=["grid", "continuous"],
        default="grid",
        help="--sim romexp: the truth file read multilinearly, or the forecast plus BLE's error at the exact point "
        "(the error's draws from --starts, else drawn from the seed)",
    )
    ap.add_argument(
        "--pump-spread",
        action="store_true",
        help="--sim romexp: the pump rate varies per episode and step as BLE's (pressure_balloon.PumpSpread)",
    )
    ap.add_argument("--table", nargs="+", metavar="FILE", help="only print the table of saved results")
    a = ap.parse_args(argv)
    try:
        if a.table:
            data = stats.merge([json.loads(Path(f).read_text()) for f in a.table])
            seeds = parse_seeds(a.seeds) if a.seeds else None
        else:
            if not a.seeds or not a.out:
                raise BLERunError("--seeds and --out are required (or --table FILE...)")
            data = run(a)
            seeds = parse_seeds(a.seeds)
    except BLERunError as exc:
        print(f"romexp-ble: {exc}", file=sys.stderr)
        raise SystemExit(1) from None
    first = a.label if not a.table else None
    print(stats.table(data, seeds=seeds, first=first))


if __name__ == "__main__":
    main()
