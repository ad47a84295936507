name: hostile
states: [x]
equations: [x]
reference:
  <<: {a: 1}
