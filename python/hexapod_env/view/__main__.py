"""``python -m hexapod_env.view``: a Rerun recording of a telemetry log (``hexapod_env.view``)."""

import sys

from hexapod_env.view.cli import main

sys.exit(main())
