blocks:
- {name: "2x2_brick_1", type: "brick_2x2", color: "green", pos: [-0.032, 0.18, 0], rotation: [0, 0, 90]}
- {name: "2x2_brick_2", type: "brick_2x2", color: "yellow", pos: [0.032, 0.18, 0], rotation: [0, 0, 0]}
- {name: "2x2_brick_3", type: "brick_2x2", color: "yellow", pos: [0.032, 0.18, 0.0192], rotation: [0, 0, 90]}
