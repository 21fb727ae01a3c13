# The paper's tabletop: the arms stand at the table's back edge (their bases are not checked
# against it), the top surface is at z = 0.
version: 1
obstacles:
  - {name: table, box: [0.8, 1.6, 0.04], xyz: [0.5, 0.0, -0.02]}
