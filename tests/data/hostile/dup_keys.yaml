name: a
name: b
states: [x]
equations: [x]
