"""`python -m sim_worker.cli` == `uavsim`."""

from sim_worker.cli.main import main

main()
