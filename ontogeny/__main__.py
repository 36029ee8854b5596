"""``python -m ontogeny``."""

import sys

from ontogeny.cli import main

sys.exit(main())
