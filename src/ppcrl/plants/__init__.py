"""Plants other than the compiled first-order model: a 6-DOF aircraft in JSBSim
(`jsbsim_plant`) flown by an inner-loop autopilot (`autopilot`) that tracks the formation
controller's (v*, ψ*, θ*). They run through the Python-level driver
(`ppcrl.engine.python_driver`); docs/plants.md compares them with the first-order model."""
