// qLapNavTaskRunner: runs long work (registration, segmentation) off the GUI
// thread so the window stays responsive, with progress and the result handed
// back on the GUI thread. The work must not touch the scene: it gets copies
// of what it needs, and `apply` (on the GUI thread) writes the result, as
// Slicer's CLI modules do with their input and output nodes.
#ifndef qLapNavTaskRunner_h
#define qLapNavTaskRunner_h

#include <QObject>
#include <QString>

#include <functional>
#include <memory>

class qLapNavTaskRunner : public QObject
{
  Q_OBJECT
public:
  /// Called on the worker thread with a progress callback (fraction in [0, 1], stage).
  using Work = std::function<void(const std::function<void(double, const QString&)>& progress)>;
  /// Called on the GUI thread after the work finished; error is empty on success.
  using Done = std::function<void(const QString& error)>;

  explicit qLapNavTaskRunner(QObject* parent = nullptr);
  ~qLapNavTaskRunner() override;

  bool isRunning() const;
  /// Starts `work`; refused (false) while another task runs.
  bool start(const QString& name, Work work, Done done);
  /// Blocks (processing events) until the current task finished; for tests
  /// and for closing the window. False on timeout.
  bool waitForFinished(int milliseconds);

signals:
  void started(const QString& name);
  void progress(double fraction, const QString& stage);
  void finished(const QString& name, const QString& error);

private:
  struct Private;
  std::unique_ptr<Private> d;
};

#endif
