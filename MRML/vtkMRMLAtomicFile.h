// Atomic replacement of a set of files: each file is written under a
// temporary name in its own folder (same extension, so format-by-extension
// writers still work), flushed to disk, and only renamed over the final name
// once every file of the set was written. If anything fails before Commit,
// Abort (or the destructor) removes the temporaries and the old files stay.
// A set of several files is committed through a journal (the list of renames,
// itself written atomically): a crash during the renames is rolled forward by
// RecoverJournal on the next load, so a reader sees the old set or the new
// one, never a mixture. This is the write-ahead idea of database recovery.
#ifndef vtkMRMLAtomicFile_h
#define vtkMRMLAtomicFile_h

#include <string>
#include <utility>
#include <vector>

class vtkMRMLAtomicFileSet
{
public:
  vtkMRMLAtomicFileSet() = default;
  ~vtkMRMLAtomicFileSet();
  vtkMRMLAtomicFileSet(const vtkMRMLAtomicFileSet&) = delete;
  vtkMRMLAtomicFileSet& operator=(const vtkMRMLAtomicFileSet&) = delete;

  /// Returns the temporary path to write instead of `finalPath`.
  std::string Stage(const std::string& finalPath);
  /// Flushes and renames every staged file onto its final name; the scene
  /// file, staged last, is renamed last. False with `error` set on failure.
  /// With a journal path, the renames are recorded there first.
  bool Commit(std::string& error, const std::string& journalPath = std::string());
  /// Completes the renames of an interrupted commit, if `journalPath` exists.
  /// Returns false with `error` set when the journal is unreadable.
  static bool RecoverJournal(const std::string& journalPath, std::string& error);
  /// Removes every temporary file not yet committed.
  void Abort();

  /// Writes `content` to `path` and flushes it to disk (fsync).
  static bool WriteTextFile(const std::string& path, const std::string& content, std::string& error);

  // Test hooks, so that tests can prove a failed or interrupted save loses nothing.
  /// The n-th storage write from now (0 = the next one) reports failure; -1 disables.
  static void SetInjectWriteFailureAfter(int n);
  static bool ShouldInjectWriteFailure();
  /// The process kills itself (SIGKILL) at the n-th crash point from now; -1 disables.
  static void SetCrashAfter(int n);
  /// Called by the scene between the files it writes during a save.
  static void CrashPoint();

private:
  std::vector<std::pair<std::string, std::string>> Staged; // temporary, final
};

#endif
