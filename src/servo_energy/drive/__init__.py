"""The co-simulation plant's executable specification: Modelica-style components and their drivetrain.

``parameters`` declares the plant's parameters (the plant-record keys, numpy-free:
the FMUs import it); ``components`` holds the parts (winding, friction, brake
motor, inverter, DC bus, cascaded drive), each with SI parameters and its
equations in its docstring; ``drivetrain`` connects them and integrates the whole
with the implicit midpoint rule, so that every energy term closes exactly per
sub-step.  The compiled ServoPlant FMU (``fmu_src/servo_plant/``) implements the
same equations in C and is tested against this specification.
"""
