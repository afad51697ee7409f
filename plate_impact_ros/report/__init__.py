"""The reproduction report: the paper's Figs. 2-6 and stated numbers from the package's solver.

``plate-impact reproduce --output DIR`` (``plate_impact_ros.cli.reproduce``) runs the paper's
cases (``cases``) through ``solver.solve`` in a process pool (``runs``), derives the compared
quantities from the solutions (``metrics``), draws the figures with matplotlib's Agg backend
(``figures``), builds the table of the paper's numbers beside the package's (``table``) and
writes ``report.md`` embedding them (``markdown``). ``build.reproduce`` ties them together.
"""
