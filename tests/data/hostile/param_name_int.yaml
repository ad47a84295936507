name: hostile
states: [x]
parameters: {1: 2.0}
equations: [x]
