# tests: targets are added by later parts.
