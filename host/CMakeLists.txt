# host: targets are added by later parts.
