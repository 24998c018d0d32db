# Default mission world: a 10 m x 10 m field like the paper's sphereWorld (2D, map frame, m).
# The dock is where the mission starts and ends. Obstacles are placed between consecutive
# targets, several of them head-on on the straight line between two targets (the classic APF
# local minimum) and one next to a target (goal near an obstacle, where the paper's APF stalls).
frame_id: map
dock: [0.0, 0.0]
targets:
  - {name: T1, position: [1.5, 6.0]}
  - {name: T2, position: [3.5, 8.5]}
  - {name: T3, position: [6.5, 7.5]}
  - {name: T4, position: [8.5, 4.0]}
  - {name: T5, position: [6.0, 1.5]}
  - {name: T6, position: [3.0, 4.0]}
obstacles:
  - {name: O1, position: [0.75, 3.0], radius: 0.6}   # head-on between the dock and T1
  - {name: O2, position: [2.6, 7.4], radius: 0.45}
  - {name: O3, position: [5.0, 8.0], radius: 0.6}    # head-on between T2 and T3
  - {name: O4, position: [7.5, 5.8], radius: 0.5}
  - {name: O5, position: [8.6, 4.9], radius: 0.35}   # next to T4 (goal near obstacle)
  - {name: O6, position: [7.2, 2.8], radius: 0.5}
  - {name: O7, position: [4.6, 2.8], radius: 0.5}
  - {name: O8, position: [5.2, 5.2], radius: 0.8}
  - {name: O9, position: [1.5, 2.0], radius: 0.5}    # head-on between T6 and the dock
