"""Monte Carlo campaigns: a spec read into its runs (campaign_spec), a run or a batch as a
task (task), where tasks execute (backends: this machine or Dask), and the driver."""
