"""A stand-alone Zenoh router for the stand (PyPI eclipse-zenoh has no zenohd; a router session does it).

    python -m bus.transports.zenoh_router [--listen tcp/127.0.0.1:7447] [--connect tcp/OTHER:7447] [--json]

Every stand process then joins it as a client (``--can zenoh:tcp/HOST:7447``, or
``--bus-kwargs connect=tcp/HOST:7447`` for python-can's tools). Routers on several machines are linked
with ``--connect``. Multicast and gossip scouting stay off. Runs until interrupted (SIGINT/SIGTERM);
exit 2 for a bad endpoint or an address already in use.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading

from bus.transports.zenoh_config import DEFAULT_ENDPOINT, ZenohConfigError, open_session


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bus.transports.zenoh_router",
                                 description="A stand-alone Zenoh router for the stand.")
    ap.add_argument("--listen", default=DEFAULT_ENDPOINT,
                    help=f"endpoint(s), comma-separated (default {DEFAULT_ENDPOINT})")
    ap.add_argument("--connect", default=None, help="other routers to link to, comma-separated")
    ap.add_argument("--config", default=None, help="a Zenoh JSON5 configuration file as the base")
    ap.add_argument("--json", action="store_true", help="print one JSON object when the router is up")
    args = ap.parse_args(argv)
    # SIGTERM stops the router cleanly (exit 0) from before it says it is up: whoever reads that line may
    # signal at once (a handler installed after the line lost that race under load: killed by the signal)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        session, link = open_session("router", args.listen, args.connect, args.config)
    except (ZenohConfigError, ConnectionError) as exc:
        print(f"zenoh_router: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        info = {"zid": str(session.zid()), "listen": list(link.listen), "connect": list(link.connect)}
        print(json.dumps(info), flush=True)
    else:
        print(f"zenoh router {session.zid()} ({link.describe()}); Ctrl-C to stop", flush=True)
    try:
        stop.wait()
    except KeyboardInterrupt:
        pass
    session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
