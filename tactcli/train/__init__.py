"""`tactcli train`: fit the histogram likelihood model (eqs. 1-2) to a dataset file."""
