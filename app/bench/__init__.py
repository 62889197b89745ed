"""Benchmarks behind `learning-camera bench`."""
