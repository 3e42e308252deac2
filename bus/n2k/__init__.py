"""NMEA 2000 on CAN: identifiers (`ids`), PGN layouts and the raw codec (`pgns`), engineering units
(`units`), fast packets (`fastpacket`), NAME and address claim (`claim`), System Time (`systime`) and the
node (`node.N2kNode`). See docs/bus.md."""
