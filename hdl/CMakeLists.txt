# hdl: targets are added by later parts.
