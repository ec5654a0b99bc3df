"""Worked examples on the built-in BR-400 cab; each module has a ``main()`` returning
its results and prints its tables when run (``python -m examples.<name>``)."""
