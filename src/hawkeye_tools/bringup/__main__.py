import sys

from hawkeye_tools.bringup.main import main

sys.exit(main())
