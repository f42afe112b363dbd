"""Hydra configuration groups of sim2real, shipped as package data (``sim2real.conf``)."""
