# Dish-rack loading (section 5.4, Fig 5.6a): plates of varied radius, mass and friction in the
# evenly spaced slots of a rack; Panda with a wrist RGB camera and finger-pad tactile sensing.
name: pvp.dish_rack
num_plates: 3
image_size: 128          # side of the wrist frame wrist_rgb (the dissertation's 128x128)
control_timestep: 0.2    # seconds per policy action (5 Hz)
