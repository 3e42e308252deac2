"""`python -m bus.native_cli build | status | clean [--json]`: the build of the compiled frame path
(`bus.native`)."""

from __future__ import annotations

import sys

from bus import native


def main(argv: list[str] | None = None) -> int:
    import argparse
    import json

    ap = argparse.ArgumentParser(prog="python -m bus.native_cli", description=__doc__.splitlines()[0])
    ap.add_argument("command", choices=("build", "status", "clean"))
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--if-needed", action="store_true", help="build: only if not built or stale")
    args = ap.parse_args(argv)
    current = all(native.extensions(m) for m in native.MODULES) and not native.stale()
    if args.command == "build" and args.if_needed and current:
        out: dict[str, object] = {"built": [], "current": True}
    elif args.command == "build":
        try:
            made = native.build()
        except Exception as exc:  # no compiler, no mypy, a mypyc error: the pure path stays
            print(f"bus.native: not built ({type(exc).__name__}: {exc}); the pure-Python path is used",
                  file=sys.stderr)
            return 1
        out = {"built": [str(p.relative_to(native.ROOT)) for p in made]}
    elif args.command == "clean":
        out = {"removed": [str(p.relative_to(native.ROOT)) for p in native.clean()]}
    else:
        out = native.status()
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
