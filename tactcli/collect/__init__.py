"""`tactcli collect`: the paper's tapping grid (Sec. 3.3) to a dataset file."""
