"""`autopilot identify DIR|LOG...`: the sea trials' logs read off the bus, and the models identified.

The bus side of the identification (like `node.py` and `run_cli.py`, this module may import `bus/`): candump
logs (plain or ``.gz``, `bus.logfiles`; a run folder writes ``candump.log.gz``) decoded with the project's
one codec (`bus.n2k.pgns`, `bus.n2k.units`): heading 127250 (true), rate of turn 127251, rudder angle 127245
(the gear's Position, instance 0; the autopilot's order frames carry none), speed through water 128259, and
the autopilot's 65300 status (its mode) to find the TRIAL mode's window; the wind instrument's 130306
(apparent wind) and the GNSS's 129026 where the bus carries them (the true wind, the measured disturbance of
the wind's yaw moment and sway force). The models are fitted by `firmware.design.identify` (docs/firmware.md
"Identification").
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from bus.logfiles import log_path, read_can_log
from bus.n2k import ids, proprietary
from bus.n2k.pgns import DecodeError, decode_raw
from bus.n2k.units import to_si
from firmware.design.identify import (
    PGN_COGSOG,
    PGN_HEADING,
    PGN_ROT,
    PGN_RUDDER,
    PGN_STW,
    PGN_WIND,
    IdentifyError,
    Point,
    Series,
    identify_series,
)

LOG_NAMES = ("candump.log", "candump.log.gz")
WIND_APPARENT = 2  # 130306 reference: apparent


def log_files(paths: Iterable[str | Path]) -> list[Path]:
    """Each argument a log, a run folder (its candump.log[.gz]) or a folder of run folders."""
    out: list[Path] = []
    for a in paths:
        p = Path(a)
        if p.is_dir():
            own = [p / n for n in LOG_NAMES if (p / n).is_file()]
            if own:
                out.append(own[0])
                continue
            subs = sorted(d for d in p.iterdir() if d.is_dir() and any((d / n).is_file() for n in LOG_NAMES))
            if not subs:
                raise IdentifyError(f"{p}: no candump.log or candump.log.gz in it or in its folders")
            out.extend(next(d / n for n in LOG_NAMES if (d / n).is_file()) for d in subs)
        else:
            lp = log_path(p)
            if not lp.is_file():
                raise IdentifyError(f"{p}: no such log")
            out.append(lp)
    return out


def read_series(path: Path) -> Series:
    s = Series(str(path))
    try:
        for msg in read_can_log(path):
            if not msg.is_extended_id:
                continue
            cid = ids.split(msg.arbitration_id)
            pgn, t, data = cid.pgn, float(msg.timestamp), bytes(msg.data)
            try:
                if pgn == PGN_HEADING:
                    v = to_si(pgn, decode_raw(pgn, data))
                    if v.get("reference") == 0 and v.get("heading") is not None:
                        s.heading.append((t, float(v["heading"])))  # type: ignore[arg-type]
                elif pgn == PGN_ROT:
                    v = to_si(pgn, decode_raw(pgn, data))
                    if v.get("rate") is not None:
                        s.rot.append((t, float(v["rate"])))  # type: ignore[arg-type]
                elif pgn == PGN_RUDDER:
                    v = to_si(pgn, decode_raw(pgn, data))
                    if v.get("instance") == 0 and v.get("position") is not None:
                        s.rudder.append((t, float(v["position"])))  # type: ignore[arg-type]
                elif pgn == PGN_STW:
                    v = to_si(pgn, decode_raw(pgn, data))
                    if v.get("speedWaterReferenced") is not None:
                        s.stw.append((t, float(v["speedWaterReferenced"])))  # type: ignore[arg-type]
                elif pgn == PGN_COGSOG:
                    v = to_si(pgn, decode_raw(pgn, data))
                    if v.get("cogReference") == 0 and v.get("cog") is not None and v.get("sog") is not None:
                        s.cogsog.append((t, float(v["cog"]), float(v["sog"])))  # type: ignore[arg-type]
                elif pgn == PGN_WIND:
                    v = to_si(pgn, decode_raw(pgn, data))
                    if (v.get("reference") == WIND_APPARENT and v.get("windSpeed") is not None
                            and v.get("windAngle") is not None):
                        s.wind.append((t, float(v["windSpeed"]), float(v["windAngle"])))  # type: ignore[arg-type]
                elif pgn == proprietary.STATUS_PGN:
                    st = proprietary.decode_status(data)
                    if st is not None:
                        s.mode.append((t, st["mode"]))
            except (DecodeError, KeyError, ValueError, TypeError):
                continue  # a short or malformed frame: not a measurement
    except (OSError, EOFError) as exc:
        raise IdentifyError(f"{path}: cannot read the log: {exc}") from None
    return s


def identify(paths: Iterable[str | Path], spread_check: bool = True,
             nonlinear: bool = True, weather: bool = False) -> tuple[list[Point], list[str]]:
    """Every log: the points that identified (sorted by speed) and the refusals (one line each);
    `spread_check`, `nonlinear`, `weather` as `identify_series` (False: the identification before the
    refits, the cubic model or the weather model, for the benches)."""
    points, errors = [], []
    for p in log_files(paths):
        try:
            points.append(identify_series(read_series(p), spread_check=spread_check, nonlinear=nonlinear,
                                          weather=weather))
        except IdentifyError as exc:
            errors.append(str(exc))
    points.sort(key=lambda q: q.speed)
    return points, errors


