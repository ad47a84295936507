from dynsys.cli.main import main

main()
