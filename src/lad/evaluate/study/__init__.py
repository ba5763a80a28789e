"""The intention-inference study (thesis §3.4): stimuli, protocol, IIHS scores and a simulated participant."""
