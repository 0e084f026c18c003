# CPack: `ninja -C build package` writes two packages:
#   reefsearch_<version>_amd64.deb        the CLI (reefsearch + its engine), the studio, the desktop
#                                         entry and the icon; no LibTorch: the classic backend, the
#                                         workbench, tracking, clustering and search all work;
#   reefsearch-torch_<version>_amd64.deb  the LibTorch plugin (lib/reefsearch/libreefsearch-torch.so,
#                                         core/util/plugin.h): the resnet18 backend and training.
# Without the second, a command that needs it says so and names the package.
# The survey recipes (docs/survey.md) go with the main package, so every machine of a GNU parallel
# or SLURM run has them: /usr/share/reefsearch/survey/.
install(PROGRAMS survey/make_shard.sh survey/combine_shards.sh survey/track_shards.sh survey/slurm_submit.sh
                 survey/slurm_shards.sbatch
        DESTINATION share/reefsearch/survey)

set(CPACK_GENERATOR "DEB")
set(CPACK_PACKAGE_NAME "reefsearch")
set(CPACK_PACKAGE_VERSION "${PROJECT_VERSION}")
set(CPACK_PACKAGE_CONTACT "ReefSearch developers <reefsearch@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Visual similarity search for underwater robots, from unlabelled reef video")
set(CPACK_DEBIAN_PACKAGE_SECTION "science")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_PACKAGING_INSTALL_PREFIX "/usr")
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL main)
set(CPACK_DEBIAN_MAIN_PACKAGE_NAME "reefsearch")
if(TARGET reefsearch-torch)
  list(APPEND CPACK_COMPONENTS_ALL torch)
  set(CPACK_DEBIAN_TORCH_PACKAGE_NAME "reefsearch-torch")
  set(CPACK_DEBIAN_TORCH_PACKAGE_DEPENDS "reefsearch (= ${PROJECT_VERSION})")
  set(CPACK_COMPONENT_TORCH_DESCRIPTION "ReefSearch's LibTorch plugin: the resnet18 backend and training")
endif()
include(CPack)
