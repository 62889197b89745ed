"""The service's REST routes and websocket."""
