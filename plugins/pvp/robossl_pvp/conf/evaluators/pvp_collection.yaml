# Fig 5.7 (section 5.4.1): the PvP cycle with neither, either or both of CCG and TR over the
# same episode seeds; failures by cause and episodes collected per intervention.
collection:
  name: pvp.collection
  num_episodes: 128      # per setting, as the dissertation
  target: plates
  # Perception error of the planned grasp poses, std per axis (metres, degrees). 0: the
  # exact mesh grasps, which close centred on the plate, so CCG has no preload to relieve.
  grasp_noise_t: 0.0
  grasp_noise_deg: 0.0
