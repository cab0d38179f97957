# Issue 20 section 2a: the training demonstrations' recorded actions replayed open loop from
# their own start states must place, or the data (or the controller) is wrong.
pvp:
  replay:
    name: pvp.replay
    num_demos: 8
    target: plates
