"""Devices on the bus that are neither the autopilot nor the plant: the bridge panel (`panel.BridgePanel`).

A device here is an NMEA 2000 node (and optionally an NMEA 0183 talker) built from `bus/` only, so that the
plant process (`ship-plant run`'s operator events) and the stand can both host it.
"""
