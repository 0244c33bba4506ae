"""The embedded samples, installed as package data of ``camsmooth.samples``.

``handheld.tum``: a small noisy handheld walk (written by ``make_samples.py``);
``colmap-splatam/sparse/0``: a real 50-view COLMAP model (see its ATTRIBUTION.md and LICENSE).
Find them with ``importlib.resources.files("camsmooth.samples")``.
"""
