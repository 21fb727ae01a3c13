# Grasp from the Curtained Shelf (paper, Sec. IV): the table plus a two-level shelf in front.
version: 1
obstacles:
  - {name: table, box: [0.8, 1.6, 0.04], xyz: [0.5, 0.0, -0.02]}
  - {name: shelf_back, box: [0.04, 0.8, 0.6], xyz: [0.95, 0.0, 0.3]}
  - {name: shelf_board, box: [0.35, 0.8, 0.02], xyz: [0.78, 0.0, 0.3]}
  - {name: shelf_top, box: [0.35, 0.8, 0.02], xyz: [0.78, 0.0, 0.6]}
