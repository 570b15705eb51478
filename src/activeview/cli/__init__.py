"""The ``activeview`` command line."""
