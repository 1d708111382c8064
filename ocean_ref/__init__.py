"""ocean-ref: the Mitsuba 3 physically based twin of OceanApp and the judge that compares the two.

Imports go one way: this package builds on :mod:`realtime`, never the reverse.
"""

__version__ = "0.1.0"
