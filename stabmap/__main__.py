"""``python -m stabmap`` runs the CLI (its fast path for a plain ``run``)."""

from stabmap.cli_run import main

main()
