"""`tactcli evaluate`: the paper's off-line Monte Carlo of passive and active perception."""
