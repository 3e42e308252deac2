"""bus/transports."""
