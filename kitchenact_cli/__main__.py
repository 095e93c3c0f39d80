"""``python -m kitchenact_cli``."""

from kitchenact_cli.cli import main

main()
