import sys

from sim.robot_server_c import main

sys.exit(main())
