"""Performance tools: the solver benchmark (``bench``) and its profiler helper (``profile``)."""
