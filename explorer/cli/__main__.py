"""``python -m explorer.cli``: the ``explorer`` command."""

from explorer.cli.main import main

raise SystemExit(main())
