"""The paper's figures and a summary table from run directories (``sim2real-plot``).

Data flows one way: :mod:`.runs` (find and load run dirs) -> :mod:`.groups` (replicates by algo x case x backend x
swept values) -> :mod:`.stats` / :mod:`.measures` (bands over seeds, time axes, reaching a reward) -> one module
per figure (:mod:`.curves`, :mod:`.sweep`, :mod:`.evaluation`, :mod:`.sim_vs_real`, :mod:`.trajectories`) and
:mod:`.summary`; :mod:`.report` runs them all.
"""
