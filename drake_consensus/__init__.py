"""drake_consensus: consensus and formation control on SE(3) as Drake block diagrams.

Maths core (numpy only): :mod:`lie`, :mod:`representations`, :mod:`edges`, :mod:`graphs`,
:mod:`laws`, :mod:`dynamic_laws`. Drake systems: :mod:`drake_consensus.systems`.
Conventions: docs/conventions.md.
"""

__version__ = "0.1.0"
