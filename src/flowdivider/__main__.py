import sys

from flowdivider.cli.main import main

sys.exit(main())
