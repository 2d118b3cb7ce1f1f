blocks:
- {name: "2x2_brick_1", type: "brick_2x2", color: "yellow", pos: [-0.016, 0.132, 0], rotation: [0, 0, 0]}
- {name: "4x2_brick_2", type: "brick_4x2", color: "blue", pos: [-0.032, 0.132, 0.0192], rotation: [0, 0, 90]}
