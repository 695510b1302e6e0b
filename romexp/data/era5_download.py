"""``romexp-era5``: fetch the paper's ERA5 winds from the Copernicus Climate Data Store.

Builds ``cdsapi`` requests for ``reanalysis-era5-pressure-levels`` (u, v, w, t and geopotential
on the paper's levels and box, NetCDF) and downloads them with the user's own credentials
(``~/.cdsapirc``, the file named by ``CDSAPI_RC``, or ``CDSAPI_URL`` + ``CDSAPI_KEY``).
A CDS request is the product year x month x day x time, so days are grouped by month: one
request, one file ``era5_YYYY-MM.nc`` per month. ``--dry-run`` prints the requests as JSON.

    romexp-era5 --days random:36:2023-01-01:2023-06-30 --seed 0 --out data/era5
    romexp-era5 --days 2023-03-01 2023-03-09 --hours 0-23 --out data/era5 --dry-run

cdsapi is optional (``pip install 'romexp[era5]'``); without it, without credentials or without
network the command exits at once with a message saying which.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import socket
import sys
from collections import OrderedDict
from pathlib import Path
from urllib.parse import urlparse

import numpy as np

from romexp.data.era5 import PAPER_AREA, PAPER_LEVELS_HPA
from romexp.errors import DownloadError

DATASET = "reanalysis-era5-pressure-levels"
VARIABLES = ("u_component_of_wind", "v_component_of_wind", "vertical_velocity", "temperature", "geopotential")
CDS_HOME = "https://cds.climate.copernicus.eu"
ERA5_LEVELS_HPA = (
    1,
    2,
    3,
    5,
    7,
    10,
    20,
    30,
    50,
    70,
    100,
    125,
    150,
    175,
    200,
    225,
    250,
    300,
    350,
    400,
    450,
    500,
    550,
    600,
    650,
    700,
    750,
    775,
    800,
    825,
    850,
    875,
    900,
    925,
    950,
    975,
    1000,
)


def _dates(days) -> list[dt.date]:
    out = []
    for d in days:
        if isinstance(d, dt.date):
            out.append(d)
            continue
        try:
            out.append(dt.date.fromisoformat(str(d)))
        except ValueError:
            raise DownloadError(f"day {d!r} is not a date YYYY-MM-DD") from None
    if not out:
        raise DownloadError("no days given")
    return sorted(set(out))


def build_request(days, hours=range(24), area=PAPER_AREA, levels_hpa=PAPER_LEVELS_HPA, variables=VARIABLES) -> dict:
    """The cdsapi request for ``days`` (all in one month: CDS requests are year x month x day products)."""
    ds = _dates(days)
    months = sorted({(d.year, d.month) for d in ds})
    if len(months) > 1:
        raise DownloadError(
            f"days span {len(months)} months {months}: a CDS request is the product "
            "year x month x day, so make one request per month (plan_requests does)"
        )
    hours = sorted({int(h) for h in hours})
    if not hours or any(not 0 <= h <= 23 for h in hours):
        raise DownloadError(f"hours {hours}: UTC hours must lie in 0..23")
    area = [float(a) for a in area]
    if len(area) != 4 or not (-90 <= area[2] < area[0] <= 90):
        raise DownloadError(f"area {area}: expected [N, W, S, E] in degrees with S < N")
    levels = sorted({int(round(float(lev))) for lev in levels_hpa})
    bad = [lev for lev in levels if lev not in ERA5_LEVELS_HPA]
    if bad:
        raise DownloadError(f"pressure levels {bad} hPa are not ERA5 levels ({list(ERA5_LEVELS_HPA)})")
    return {
        "product_type": ["reanalysis"],
        "variable": list(variables),
        "year": [f"{ds[0].year:04d}"],
        "month": [f"{ds[0].month:02d}"],
        "day": [f"{d.day:02d}" for d in ds],
        "time": [f"{h:02d}:00" for h in hours],
        "pressure_level": [str(lev) for lev in levels],
        "area": area,
        "data_format": "netcdf",
        "download_format": "unarchived",
    }


def plan_requests(
    days, hours=range(24), area=PAPER_AREA, levels_hpa=PAPER_LEVELS_HPA, variables=VARIABLES
) -> list[tuple[str, dict]]:
    """(file name, request) per month of ``days``."""
    by_month: OrderedDict = OrderedDict()
    for d in _dates(days):
        by_month.setdefault((d.year, d.month), []).append(d)
    return [
        (f"era5_{y:04d}-{m:02d}.nc", build_request(group, hours, area, levels_hpa, variables))
        for (y, m), group in by_month.items()
    ]


def random_days(n: int, start: str, end: str, seed: int = 0) -> list[dt.date]:
    """``n`` distinct days drawn uniformly from [start, end] (reproducible with ``seed``)."""
    a, b = dt.date.fromisoformat(start), dt.date.fromisoformat(end)
    span = (b - a).days + 1
    if span < 1:
        raise DownloadError(f"random days: end {end} is before start {start}")
    if not 1 <= n <= span:
        raise DownloadError(f"random days: cannot pick {n} distinct days from {span}")
    pick = np.random.default_rng(seed).choice(span, size=n, replace=False)
    return sorted(a + dt.timedelta(days=int(i)) for i in pick)


def parse_days(items: list[str], seed: int) -> list[dt.date]:
    out: list[dt.date] = []
    for it in items:
        if it.startswith("random:"):
            parts = it.split(":")
            if len(parts) != 4:
                raise DownloadError(f"--days {it!r}: expected random:N:START:END, e.g. random:36:2023-01-01:2023-06-30")
            try:
                out += random_days(int(parts[1]), parts[2], parts[3], seed)
            except ValueError as exc:
                raise DownloadError(f"--days {it!r}: {exc}") from None
        elif "/" in it:
            a, b = (dt.date.fromisoformat(s) for s in it.split("/", 1))
            out += [a + dt.timedelta(days=i) for i in range((b - a).days + 1)]
        else:
            out += _dates([it])
    return _dates(out)


def parse_hours(items: list[str]) -> list[int]:
    out: list[int] = []
    for it in items:
        for part in it.split(","):
            if "-" in part:
                a, b = part.split("-", 1)
                out += list(range(int(a), int(b) + 1))
            elif part:
                out.append(int(part))
    return sorted(set(out))


def find_credentials() -> tuple[str, str]:
    """(url, key) from CDSAPI_URL/CDSAPI_KEY, else the rc file (CDSAPI_RC or ~/.cdsapirc)."""
    url, key = os.environ.get("CDSAPI_URL"), os.environ.get("CDSAPI_KEY")
    rc = Path(os.environ.get("CDSAPI_RC", os.path.expanduser("~/.cdsapirc")))
    if (url is None or key is None) and rc.is_file():
        for line in rc.read_text().splitlines():
            if ":" in line:
                k, v = line.split(":", 1)
                if k.strip() == "url" and url is None:
                    url = v.strip()
                elif k.strip() == "key" and key is None:
                    key = v.strip()
    if not url or not key:
        raise DownloadError(
            f"no CDS credentials: {rc} is missing or incomplete and CDSAPI_URL/CDSAPI_KEY are not set. "
            f"Register at {CDS_HOME}, accept the ERA5 licence, then write {rc} with two lines\n"
            f"    url: {CDS_HOME}/api\n    key: <your personal access token>"
        )
    return url, key


def check_reachable(url: str, timeout_s: float = 10.0) -> None:
    """Fail at once when the CDS host cannot be reached (cdsapi itself retries for hours)."""
    host = urlparse(url).hostname
    port = urlparse(url).port or (443 if urlparse(url).scheme == "https" else 80)
    if not host:
        raise DownloadError(f"CDS url {url!r} has no host name; fix the url line of your .cdsapirc")
    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
    except OSError as exc:
        raise DownloadError(
            f"cannot reach {host}:{port} ({exc}); check the network (proxy, firewall) and try again"
        ) from None


def download(requests: list[tuple[str, dict]], out: Path, overwrite: bool = False) -> list[Path]:
    try:
        import cdsapi
    except ImportError:
        raise DownloadError(
            "cdsapi is not installed: pip install 'romexp[era5]' (or pip install cdsapi), "
            "or use --dry-run to print the requests"
        ) from None
    url, key = find_credentials()
    check_reachable(url)
    out.mkdir(parents=True, exist_ok=True)
    client = cdsapi.Client(url=url, key=key)
    files = []
    for name, req in requests:
        target = out / name
        if target.exists() and not overwrite:
            print(f"romexp-era5: {target} exists, skipped (--overwrite to fetch it again)")
            files.append(target)
            continue
        try:
            client.retrieve(DATASET, req, str(target))
        except Exception as exc:
            raise DownloadError(f"the CDS request for {name} failed: {exc}") from None
        files.append(target)
    return files


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="romexp-era5",
        description="Download ERA5 pressure-level winds (u, v, w, t, geopotential) for romexp from the "
        "Copernicus Climate Data Store (needs cdsapi and your CDS credentials).",
    )
    p.add_argument(
        "--days",
        nargs="+",
        default=["random:36:2023-01-01:2023-06-30"],
        help="dates YYYY-MM-DD, ranges START/END, or random:N:START:END (the paper: 36 random days "
        "over 6 months; default %(default)s)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of random:N:... day picks (default %(default)s)")
    p.add_argument("--hours", nargs="+", default=["0-23"], help="UTC hours, e.g. 0-23 or 0,6,12,18 (default 0-23)")
    p.add_argument("--out", default="data/era5", help="output folder (default %(default)s)")
    p.add_argument(
        "--area",
        nargs=4,
        type=float,
        metavar=("N", "W", "S", "E"),
        default=list(PAPER_AREA),
        help="box in degrees (default the paper's 2x2 degrees around 49 N, 81 W: %(default)s)",
    )
    p.add_argument(
        "--levels",
        nargs="+",
        type=float,
        default=list(PAPER_LEVELS_HPA),
        help="pressure levels in hPa (default the ERA5 levels from 125 to 10 hPa: %(default)s)",
    )
    p.add_argument("--dry-run", action="store_true", help="print the requests as JSON and exit")
    p.add_argument("--overwrite", action="store_true", help="fetch files that already exist")
    args = p.parse_args(argv)
    try:
        days = parse_days(args.days, args.seed)
        reqs = plan_requests(days, parse_hours(args.hours), args.area, args.levels)
        if args.dry_run:
            print(
                json.dumps(
                    {
                        "dataset": DATASET,
                        "requests": [{"target": str(Path(args.out) / n), "request": r} for n, r in reqs],
                    },
                    indent=2,
                )
            )
            return 0
        files = download(reqs, Path(args.out), overwrite=args.overwrite)
    except (DownloadError, ValueError) as exc:
        print(f"romexp-era5: error: {exc}", file=sys.stderr)
        return 2
    print(
        f"romexp-era5: {len(files)} file(s) in {args.out}; run\n"
        f"    romexp experiment=paper_era5 data.paths='{Path(args.out) / '*.nc'}'"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
