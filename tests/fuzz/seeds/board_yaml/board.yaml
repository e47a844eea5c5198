family: tag36h11
tag_size: 0.05
board_size: [0.56, 0.44]
texture_region: [-0.19, -0.13, 0.19, 0.13]
tags:
  - {id: 0, center: [-0.23, 0.17], rotation: 0}
  - {id: 1, center: [0, 0.17], rotation: 0}
  - {id: 2, center: [0.23, 0.17], rotation: 0}
  - {id: 3, center: [0.23, 0], rotation: 0}
  - {id: 4, center: [0.23, -0.17], rotation: 0}
  - {id: 5, center: [0, -0.17], rotation: 0}
  - {id: 6, center: [-0.23, -0.17], rotation: 0}
  - {id: 7, center: [-0.23, 0], rotation: 0}
