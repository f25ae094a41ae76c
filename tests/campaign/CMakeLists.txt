# tests/campaign: campaigns over many hil_bench runs on Dask (campaign/, campaigns/).
#   campaign.spec   pytest -m unit: malformed campaign files (one line), points, seeds, draws, model
#                   variants, key-path edits, expressions, table/summary/boundary, progress, doctests
#   campaign.worker pytest -m unit: a point's outcome by fault injection (bad exit, no/invalid report,
#                   missing key, timeout, crash, stopped by a signal, model failed or cached)
#   campaign.run    pytest -m scenario: campaigns/small.toml on a LocalCluster (--scheduler) equals
#                   hil_bench by hand; SIGKILL mid-campaign and resume; failed model points
amb_add_pytest(NAME campaign.spec FILE tests/campaign/test_campaign_spec.py MARK unit LABELS unit)
amb_add_pytest(NAME campaign.worker FILE tests/campaign/test_campaign_worker.py MARK unit LABELS unit)
set_tests_properties(campaign.spec campaign.worker PROPERTIES TIMEOUT 120)

if(NOT AMB_BENCH_AVAILABLE)
  message(STATUS "tests/campaign: campaign.run skipped (host/bench is not built)")
  return()
endif()
amb_add_pytest(NAME campaign.run FILE tests/campaign/test_campaign_run.py MARK scenario LABELS scenario)
set_property(TEST campaign.run APPEND PROPERTY ENVIRONMENT "AMB_HIL_BENCH=$<TARGET_FILE:hil_bench>")
set_tests_properties(campaign.run PROPERTIES TIMEOUT 240)
