"""Controller banks: working points (speed ratio, Nomoto K and T) and the design parameter beta.

The paper's Table 1 uses the opposite rudder sign (K < 0). It is converted here, exactly once, to the
project's starboard-positive convention (positive rudder turns the bow to starboard: K > 0). Every Bank holds
starboard-positive K; ``paper_sign`` remembers whether to print it back in the paper's sign.

Bank TOML format (user banks and ``data/linearized.toml``)::

    name = "my-ship"
    u_nom = 7.0                 # m/s
    sign = "starboard-positive" # or "paper" (K < 0 for a starboard rudder turning the bow to starboard)
    beta = 40.0                 # optional, s
    [[points]]
    speed_ratio = 0.5
    K = 0.0129                  # 1/s
    T = 6.6299                  # s
    speed = 3.5                 # optional, m/s (default speed_ratio * u_nom)
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from firmware.core.io import MAX_POINTS

DATA_DIR = Path(__file__).resolve().parent / "data"
LINEARIZED_TOML = DATA_DIR / "linearized.toml"

# Hammoud, Table 1, as printed (paper sign: K < 0). The third K is printed -0.553; the gains need -0.0553.
PAPER_U_NOM = 12.75
PAPER_BETA = 40.0
PAPER_TABLE1 = {
    "speed_ratio": (0.5, 0.8, 1.2, 1.5),
    "K": (-0.0129, -0.0254, -0.0553, -0.1046),
    "T": (6.6299, 12.1056, 20.7414, 33.2830),
    "Kp": (-1.8328, -0.9737, -0.4797, -0.2787),
    "Ki": (-0.0162, -0.0082, -0.0038, -0.002),
    "Kd": (11.5670, 1.0736, -2.9795, -4.238),
    "gamma": (13.33, 13.33, 13.33, 13.33),
}


class BankError(ValueError):
    """A bank that cannot be used (bad file, bad values)."""


@dataclass(frozen=True)
class Point:
    speed_ratio: float
    K: float  # starboard-positive, 1/s
    T: float  # s
    speed: float  # m/s


@dataclass(frozen=True)
class Bank:
    name: str
    u_nom: float
    beta: float
    points: tuple[Point, ...] = field(default_factory=tuple)
    paper_sign: bool = False  # print K and gains in the paper's sign (K < 0)

    def thresholds(self) -> tuple[float, ...]:
        """Switching speeds (m/s): point i for stw <= thresholds[i] (the paper's rule)."""
        return tuple(p.speed for p in self.points[:-1])

    def default_point(self) -> int:
        """The controller the paper's rule picks at the nominal speed (used until the first valid speed)."""
        for i, s in enumerate(self.thresholds()):
            if self.u_nom <= s:
                return i
        return len(self.points) - 1

    def with_beta(self, beta: float | None) -> Bank:
        if beta is None or beta <= 0:
            return self
        return Bank(self.name, self.u_nom, float(beta), self.points, self.paper_sign)


def paper_bank() -> Bank:
    pts = tuple(
        Point(r, -k, t, r * PAPER_U_NOM)  # paper sign -> starboard-positive, once, here
        for r, k, t in zip(PAPER_TABLE1["speed_ratio"], PAPER_TABLE1["K"], PAPER_TABLE1["T"], strict=True)
    )
    return Bank("paper", PAPER_U_NOM, PAPER_BETA, pts, paper_sign=True)


BANK_NAMES = "paper (Table 1), linearized (the container ship's linearisation) or a bank FILE.toml"


def bank_from_dict(d: dict, source: str = "<dict>") -> Bank:
    missing = [k for k in ("u_nom", "points") if not isinstance(d, dict) or k not in d]
    if missing:
        looks = isinstance(d, dict) and any(k in d for k in ("duration", "event", "autopilot", "initial"))
        hint = "; this is a scenario: its bank is its [autopilot] bank" if looks else ""
        raise BankError(f"{source}: not a bank file: no {' and no '.join(missing)} (a bank has u_nom and "
                        "[[points]] of speed_ratio, K, T, as `ship-plant linearize --bank-toml` writes)"
                        + hint)
    try:
        name = str(d.get("name", Path(source).stem))
        u_nom = float(d["u_nom"])
        sign = str(d.get("sign", "starboard-positive"))
        beta = float(d.get("beta", PAPER_BETA))
        raw = d["points"]
    except (KeyError, TypeError, ValueError) as exc:
        raise BankError(f"{source}: bank needs u_nom and [[points]] ({exc})") from None
    if sign not in ("starboard-positive", "paper"):
        raise BankError(f"{source}: sign must be 'starboard-positive' or 'paper', not {sign!r}")
    flip = -1.0 if sign == "paper" else 1.0
    if not (u_nom > 0) or not (beta > 0):
        raise BankError(f"{source}: u_nom and beta must be positive")
    if not isinstance(raw, list) or not 1 <= len(raw) <= MAX_POINTS:
        raise BankError(f"{source}: 1..{MAX_POINTS} [[points]] needed")
    pts = []
    for i, p in enumerate(raw):
        try:
            r = float(p["speed_ratio"])
            k = flip * float(p["K"])
            t = float(p["T"])
            spd = float(p.get("speed", r * u_nom))
        except (KeyError, TypeError, ValueError) as exc:
            raise BankError(f"{source}: point {i}: needs speed_ratio, K, T ({exc})") from None
        if not (k > 0):
            raise BankError(f"{source}: point {i}: K must be > 0 in the starboard-positive sign (got {k})")
        if not (t > 0) or not (r > 0) or not (0 < spd < 655):
            raise BankError(f"{source}: point {i}: T, speed_ratio, speed must be positive (and speed < 655)")
        pts.append(Point(r, k, t, spd))
    pts.sort(key=lambda q: q.speed)
    for a, b in zip(pts, pts[1:], strict=False):
        if b.speed - a.speed < 0.05:
            raise BankError(f"{source}: points must have distinct speeds")
    return Bank(name, u_nom, beta, tuple(pts), paper_sign=False)


def load_bank_toml(path: str | Path) -> Bank:
    p = Path(path)
    try:
        with p.open("rb") as fh:
            d = tomllib.load(fh)
    except FileNotFoundError:
        raise BankError(f"{p}: no such bank file (banks: {BANK_NAMES})") from None
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise BankError(f"{p}: cannot read bank: {exc}") from None
    return bank_from_dict(d, str(p))


def linearized_bank() -> Bank:
    if not LINEARIZED_TOML.exists():
        raise BankError(
            f"the linearized bank is not generated yet ({LINEARIZED_TOML}); run "
            "`ship-plant linearize --speeds 3.5,5.6,8.4,10.5 --bank-toml` and save it there"
        )
    return load_bank_toml(LINEARIZED_TOML)


def get_bank(name: str, beta: float | None = None) -> Bank:
    """``paper``, ``linearized`` or the path of a bank TOML file; ``beta`` overrides the bank's."""
    if name == "paper":
        bank = paper_bank()
    elif name == "linearized":
        bank = linearized_bank()
    elif not name.endswith(".toml") and not Path(name).exists():
        raise BankError(f"unknown bank {name!r}: {BANK_NAMES}")
    else:
        bank = load_bank_toml(name)
    return bank.with_beta(beta)
