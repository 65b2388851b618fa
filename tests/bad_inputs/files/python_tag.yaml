name: !!python/object:os.system {}
