"""Campaigns: one hil_bench scenario over a grid of speeds, disturbance levels, controller
variants, model errors and noise seeds — hundreds to thousands of hil_bench runs on Dask.

``python -m campaign run CAMPAIGN.toml --out DIR`` (docs/campaigns.md). Parts:
:mod:`campaign.spec` (the campaign file), :mod:`campaign.plan` (points, seeds, draws, model
variants), :mod:`campaign.worker` (the tasks on the Dask workers), :mod:`campaign.runner`
(execution, resume), :mod:`campaign.table` (table and summary), :mod:`campaign.plots`.
"""
