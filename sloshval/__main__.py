import sys

from sloshval.cli import main

sys.exit(main())
