"""MuJoCo side of the arm-hand: robot description, scene composition, objects, physics."""
