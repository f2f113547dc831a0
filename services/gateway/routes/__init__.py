"""The gateway's routers, one resource family per module."""
