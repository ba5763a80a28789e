"""The web teleoperation app: lad serve (server, pages) and the intention-inference study."""
