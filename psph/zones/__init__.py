"""Open boundaries: inlet and outlet buffer zones (checks of a case's zones, the zones at run time)."""
