"""``python -m tfs_kin.robots [DIR]``: regenerate the URDFs (default ``urdf/``)."""

import sys

from .urdf_gen import main

sys.exit(main())
