"""amb-hil model generator: rotor FE, actuator, state space, controller, fixed point, MAC programs.

Run as ``python -m gen SUBCOMMAND``; ``python -m gen --help`` lists the subcommands.
"""
