"""JSBSim's imperial units and ppcrl's SI ones: the one place the factors live."""

FT = 0.3048  # m per ft
G0 = 9.80665  # m/s², standard gravity
