"""``python -m hexapod_env.paper``: the figures and claims.md (``hexapod_env.paper``)."""

from hexapod_env.paper.cli import main

raise SystemExit(main())
