"""Simulated approval scripts: operator models that drive whole runs unattended."""
