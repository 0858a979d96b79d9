"""Certificate checks of the design: DARE, closed-loop stability, (12), rank F."""
