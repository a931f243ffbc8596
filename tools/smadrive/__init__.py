"""smadrive host tools: compile, check and show SMA coil pattern tables (format v1).

Layering (like esptool): the ``smadrive`` command line (``smadrive.cli``) is a thin shell over
a documented Python API:

- ``smadrive.units``    quantities with units ("0.2 s", "60 %") to SI floats
- ``smadrive.source``   the TOML pattern source to a model (``load_source``)
- ``smadrive.compiler`` model to a table (``compile_source``), with the run check mapped back
- ``smadrive.table``    the v1 binary: ``encode``, ``decode``, ``validate``, ``canonical_text``
- ``smadrive.limits``   the per-channel limit state machine and the worst-case run check
"""

__version__ = "0.1.0"
