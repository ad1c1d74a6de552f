name: simulator_restart
description: The simulator process is restarted at 3 s on a noncontacting seal (its data time starts again at 0); the monitor follows the new clock without a contact alarm
preset: set1_no_contact
duration: 8.0
timeline:
  - {at: 3.0, call: restart_simulator}
expect:
  - {never: WARN}
  - {final: OK}
