"""`python -m tactcli` runs the command-line interface."""

from tactcli.cli import main

if __name__ == "__main__":  # worker processes (process pools, Dask) import this module too
    main()
