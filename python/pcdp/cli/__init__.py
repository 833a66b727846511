"""The console scripts: one module per command (``pcdp-train``, ``pcdp-eval``, ``pcdp-explore``,
``pcdp-demos``, ``pcdp-figure``), each with ``parse_args`` and ``main``; the work they start lives
in the library modules beside this package."""
