# verilator: targets are added by later parts.
