"""Simulated robot controllers: what a real one does at the other end of a driver."""
