# LEO debris field (3D): six debris objects to visit around a depot in low Earth orbit.
# Frame: the LVLH frame of the reference orbit (origin on the circular reference orbit, x radial
# outward, y along-track, z cross-track; m), the frame of the Clohessy-Wiltshire plant of
# config/leo_mission.yaml. The field spans about 230 m radially, 380 m along-track and 130 m
# cross-track. The dock (the depot) is at the origin of the frame.
#
# Obstacles are keep-out spheres around other debris, sized like real ones: 10-25 m radius
# around objects of 1-10 m (a spent upper stage is ~11 m x 4 m; keep-out spheres of
# proximity operations are tens of metres). Several sit head-on on the straight line between
# two consecutive targets of the shortest tour (the classic APF local minimum), one next to a
# target (goal near an obstacle), like config/default_world.yaml at 30x the scale.
frame_id: lvlh
dock: [0.0, 0.0, 0.0]
targets:
  - {name: T1, position: [60.0, 120.0, 30.0]}
  - {name: T2, position: [-40.0, 250.0, -20.0]}
  - {name: T3, position: [90.0, 320.0, 50.0]}
  - {name: T4, position: [-110.0, 180.0, 70.0]}
  - {name: T5, position: [-80.0, 40.0, -60.0]}
  - {name: T6, position: [120.0, -60.0, -40.0]}
obstacles:
  - {name: O1, position: [60.0, -30.0, -20.0], radius: 12.0}   # head-on, dock - T6
  - {name: O2, position: [92.0, 30.0, -8.0], radius: 15.0}     # near the T6 - T1 line
  - {name: O3, position: [75.0, 220.0, 40.0], radius: 20.0}    # head-on, T1 - T3
  - {name: O4, position: [100.0, 300.0, 70.0], radius: 10.0}   # next to T3 (goal near obstacle)
  - {name: O5, position: [25.0, 290.0, 20.0], radius: 15.0}    # near the T3 - T2 line
  - {name: O6, position: [-75.0, 215.0, 25.0], radius: 18.0}   # head-on, T2 - T4
  - {name: O7, position: [-95.0, 110.0, 5.0], radius: 25.0}    # head-on, T4 - T5
  - {name: O8, position: [0.0, 150.0, -40.0], radius: 20.0}
  - {name: O9, position: [-45.0, 15.0, -25.0], radius: 10.0}   # near the T5 - dock line
