"""`python -m tactcli` runs the command-line interface."""

from tactcli.cli import main

main()
