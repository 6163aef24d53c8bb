# Build every firmware in this folder: `make -C firmware`
SUBDIRS := triggerbox
.PHONY: all clean $(SUBDIRS)
all: $(SUBDIRS)
$(SUBDIRS):
	$(MAKE) -C $@
clean:
	for d in $(SUBDIRS); do $(MAKE) -C $$d clean; done
