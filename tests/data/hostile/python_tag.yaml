name: !!python/object/apply:os.system ['touch pwned']
states: [x]
equations: [x]
