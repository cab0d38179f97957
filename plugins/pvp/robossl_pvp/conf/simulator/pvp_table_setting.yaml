# Table setting (section 5.4, Fig 5.6b): a bowl onto a plate and a cup onto a coaster.
name: pvp.table_setting
image_size: 128
control_timestep: 0.2
