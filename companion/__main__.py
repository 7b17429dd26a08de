"""``python -m companion`` = the ``companion`` console script."""

import sys

if len(sys.argv) > 1 and sys.argv[1] in ("teach", "frame"):  # thin clients: skip the daemon's imports
    from companion.ground_cli import main as ground_main

    sys.exit(ground_main(sys.argv[1:]))

from companion.cli import main  # noqa: E402

sys.exit(main())
